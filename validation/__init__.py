"""afford.validation: validating hypotheses by touching (force strategies 1a/1b, 2a/2b, 3).

Not implemented yet: no open issue covers this stage so far. The rule engine already attaches
each hypothesis' validation plan (strategy, direction, thresholds, confidence policy).
"""
