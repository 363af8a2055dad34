//! Prediction improvement over windows (the `tp-pi` condition, docs/model.md §4): a
//! task keeps the absolute prediction errors of its last 2W trials; its
//! signal is max(0, mean of the older W − mean of the newer W), and 0 until
//! it has 2W trials.

/// Largest window W a configuration may ask for.
pub const MAX_WINDOW: usize = 64;

/// The last 2W errors of one task, in a ring.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorWindow {
    errors: [f64; 2 * MAX_WINDOW],
    /// Errors stored (at most 2W).
    len: u16,
    /// Slot the next error goes to.
    head: u16,
}

impl Default for ErrorWindow {
    fn default() -> Self {
        Self { errors: [0.0; 2 * MAX_WINDOW], len: 0, head: 0 }
    }
}

impl ErrorWindow {
    /// Adds the error of the newest trial (dropping the oldest beyond 2W) and
    /// returns the improvement signal with window `w` (1 ≤ w ≤ MAX_WINDOW).
    /// Sums run from the oldest error to the newest.
    pub fn push(&mut self, error: f64, w: usize) -> f64 {
        let cap = 2 * w;
        self.errors[self.head as usize] = error;
        self.head = ((self.head as usize + 1) % cap) as u16;
        self.len = (self.len as usize + 1).min(cap) as u16;
        if (self.len as usize) < cap {
            return 0.0;
        }
        // Full: the oldest error sits at `head`.
        let at = |i: usize| self.errors[(self.head as usize + i) % cap];
        let older: f64 = (0..w).map(at).sum();
        let newer: f64 = (w..cap).map(at).sum();
        (older / w as f64 - newer / w as f64).max(0.0)
    }

    /// Errors stored so far (at most 2W).
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// The ring's slots (only the first 2W are used) and the next slot.
    pub fn slots(&self) -> (&[f64; 2 * MAX_WINDOW], usize) {
        (&self.errors, self.head as usize)
    }

    /// A window rebuilt from what [`ErrorWindow::slots`] and
    /// [`ErrorWindow::len`] returned; `None` if `len` or `head` is out of range.
    pub fn from_parts(errors: [f64; 2 * MAX_WINDOW], len: usize, head: usize) -> Option<Self> {
        let fits = len <= 2 * MAX_WINDOW && head < 2 * MAX_WINDOW;
        fits.then_some(Self { errors, len: len as u16, head: head as u16 })
    }

    /// Whether no error is stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_until_two_windows_then_older_minus_newer() {
        let mut win = ErrorWindow::default();
        // W = 2: errors 1, 1, 0.5 give nothing yet (fewer than 4 trials).
        assert_eq!(win.push(1.0, 2), 0.0);
        assert_eq!(win.push(1.0, 2), 0.0);
        assert_eq!(win.push(0.5, 2), 0.0);
        // The fourth: older (1, 1) mean 1, newer (0.5, 0.25) mean 0.375.
        assert_eq!(win.push(0.25, 2), 1.0 - 0.375);
        assert_eq!(win.len(), 4);
        // Fifth drops the first: older (1, 0.5) = 0.75, newer (0.25, 0) = 0.125.
        assert_eq!(win.push(0.0, 2), 0.75 - 0.125);
    }

    #[test]
    fn a_growing_error_gives_zero_not_a_negative_signal() {
        let mut win = ErrorWindow::default();
        for e in [0.0, 0.0, 0.5, 0.5] {
            win.push(e, 2);
        }
        assert_eq!(win.push(1.0, 2), 0.0, "max(0, ·)");
    }

    #[test]
    fn a_constant_error_gives_zero_forever() {
        // The stochastic case (ρ < 1): the error never vanishes, but it does
        // not improve either, so the signal fades to 0.
        let mut win = ErrorWindow::default();
        for _ in 0..100 {
            assert_eq!(win.push(0.3, 20), 0.0);
        }
        assert_eq!(win.len(), 40);
    }
}
