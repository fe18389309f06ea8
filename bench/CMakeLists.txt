# Side-by-side benchmarks against VTK, OpenVDB and CGAL.
