//! Line searches shared by the first-order solvers (placeholder until issue #3).
