"""Data package: the built-in rule files (Table I and per-robot profiles), found at run time
by ``afford.resources.builtin_rules``."""
