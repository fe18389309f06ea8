# quality/adapt/: metric-based anisotropic tet adaptation (see the tracker). Targets land here.
