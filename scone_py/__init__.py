"""scone-py: predictive neuromusculoskeletal simulation in the style of SCONE, on MuJoCo."""
__version__ = "0.1.0"
