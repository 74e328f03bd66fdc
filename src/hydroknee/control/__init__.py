"""Backstepping control of section 3: barrier function, disturbance observer, RBF network, the laws."""
