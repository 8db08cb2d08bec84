//! Quadrature on equally spaced samples.

/// Composite Simpson's rule for equally spaced samples (odd count).
pub fn simpson(y: &[f64], h: f64) -> f64 {
    let n = y.len();
    debug_assert!(n >= 3 && !n.is_multiple_of(2));
    let inner: f64 = (1..n - 1)
        .map(|i| if i % 2 == 1 { 4.0 * y[i] } else { 2.0 * y[i] })
        .sum();
    h / 3.0 * (y[0] + inner + y[n - 1])
}
