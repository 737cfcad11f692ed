"""afford.geometry: from sensor data to typed primitives.

Stages, one sub-package or module each: scene input (``io``), registration of RGB-D frames
(``register``), part segmentation (``segment``), primitive extraction by the paper's Algorithm 1
(``extract``, with the RANSAC fits in ``fit``) and the typed primitives handed to the engine
(``primitives``). ``synthetic`` builds ray-cast test scenes with ground truth. Importing this
package imports nothing heavy; open3d is loaded by the stages that use it.
"""
