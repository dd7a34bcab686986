"""Plain numbers of the gear model that edges (the command line, sweep specs) need without
importing JAX."""

DEFAULT_SPALL_SIZE = 4e-3
"""m: the default spall length, width and depth (paper Sec. 4.1 holds width = depth = 4 mm
and starts its length series at 4 mm)."""

MIN_POINTS_PER_MESH = 8
"""The fewest table samples per mesh period: the linear interpolant must resolve the two
switches between double and single contact in each period. With the paper's contact ratio
1.73 single contact lasts 27 % of the period; 8 samples put at least two samples in each
zone for any contact ratio between 1.25 and 1.75, fewer leave a zone with one or none (1
sample gives a constant table, 0 none at all)."""
