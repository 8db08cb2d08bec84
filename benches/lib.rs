//! Criterion benchmarks of resetshape: `cargo bench -p resetshape-bench` (see README).
