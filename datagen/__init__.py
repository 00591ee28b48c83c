"""hamgen: human-centric multi-view 3D training data from procedural rooms and Anny people."""

__version__ = "0.1.0"
