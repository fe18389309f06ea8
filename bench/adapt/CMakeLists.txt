# bench/adapt/: the UGAWG benchmark of the metric adapter. Targets land here.
