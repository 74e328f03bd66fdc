"""Closed-loop simulation: parameter packing, the compiled kernel, integrators, results."""
