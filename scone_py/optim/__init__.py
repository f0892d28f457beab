"""Optimisation: parameters, .par files, init blocks, and (later) CMA-ES and the batched objective."""
