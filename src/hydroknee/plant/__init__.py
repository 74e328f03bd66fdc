"""The plant: servo valve (3)-(4), asymmetric cylinder (1)-(2), (7)-(9), knee linkage (11)-(12)."""
