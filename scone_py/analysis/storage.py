"""OpenSim storage files (``.sto``): the reader and writer live in ``scone_py.core.storage`` (the measures read a
motion file too); this module keeps the analysis layer's name for them."""
from scone_py.core.storage import format_sto, read_sto, write_sto

__all__ = ["format_sto", "read_sto", "write_sto"]
