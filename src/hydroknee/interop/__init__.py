"""Bridges to other tools: the same kernels as python-control I/O systems."""
