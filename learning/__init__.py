"""learning: deterministic learning of motion dynamics with RBF networks.

Works on any trajectory data (simulated or logged from a real robot). It never imports softsim.
"""
__version__ = "0.1.0"
