//! Streaming run metrics: nothing here grows with the run's length, so an hour-long run costs
//! the same memory as a minute-long one.

/// A fixed-bin histogram over `[0, bins · width)` with an overflow count, for percentiles of a
/// stream without storing it. Percentiles are reported at the upper edge of their bin (at most
/// one bin width high); values in the overflow are reported as the largest value seen.
#[derive(Clone, Debug)]
pub struct Histogram {
    width: f64,
    counts: Vec<u32>,
    overflow: u64,
    total: u64,
    max: f64,
}

impl Histogram {
    /// `bins` bins of `width` each (in the unit of the values pushed).
    pub fn new(width: f64, bins: usize) -> Self {
        Self {
            width,
            counts: vec![0; bins],
            overflow: 0,
            total: 0,
            max: 0.0,
        }
    }

    /// Adds one non-negative value.
    pub fn push(&mut self, value: f64) {
        let bin = (value / self.width).floor();
        if bin >= 0.0 && (bin as usize) < self.counts.len() {
            self.counts[bin as usize] += 1;
        } else {
            self.overflow += 1;
        }
        self.total += 1;
        self.max = self.max.max(value);
    }

    /// Number of values pushed.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The largest value pushed (0 when empty).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The `q`-quantile (0 ≤ q ≤ 1): the smallest bin edge below which at least q of the
    /// values lie; 0 when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let rank = (q * self.total as f64).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (bin, &count) in self.counts.iter().enumerate() {
            seen += u64::from(count);
            if seen >= rank {
                return ((bin + 1) as f64 * self.width).min(self.max);
            }
        }
        self.max
    }
}

/// Position error of one estimator against ground truth, sampled every tick.
#[derive(Clone, Debug)]
pub struct ErrorStats {
    sum_sq: f64,
    histogram: Histogram,
}

impl Default for ErrorStats {
    fn default() -> Self {
        // 0.5 mm bins up to 20 m: p95 to half a millimetre, 160 kB.
        Self {
            sum_sq: 0.0,
            histogram: Histogram::new(0.0005, 40_000),
        }
    }
}

impl ErrorStats {
    /// Adds one error sample, m.
    pub fn push(&mut self, error_m: f64) {
        self.sum_sq += error_m * error_m;
        self.histogram.push(error_m);
    }

    /// Root-mean-square error, m (0 when empty).
    pub fn rmse_m(&self) -> f64 {
        let n = self.histogram.count();
        if n == 0 {
            0.0
        } else {
            (self.sum_sq / n as f64).sqrt()
        }
    }

    /// Largest error, m.
    pub fn max_m(&self) -> f64 {
        self.histogram.max()
    }

    /// 95th percentile, m.
    pub fn p95_m(&self) -> f64 {
        self.histogram.quantile(0.95)
    }
}

/// Mean and tail of a latency stream, µs in, ms out.
#[derive(Clone, Debug)]
pub struct LatencyStats {
    sum_us: f64,
    histogram: Histogram,
}

impl Default for LatencyStats {
    fn default() -> Self {
        // 10 µs bins up to 1 s.
        Self {
            sum_us: 0.0,
            histogram: Histogram::new(10.0, 100_000),
        }
    }
}

impl LatencyStats {
    /// Adds one latency, µs.
    pub fn push_us(&mut self, latency_us: u64) {
        self.sum_us += latency_us as f64;
        self.histogram.push(latency_us as f64);
    }

    /// Mean latency, ms (0 when empty).
    pub fn mean_ms(&self) -> f64 {
        let n = self.histogram.count();
        if n == 0 {
            0.0
        } else {
            self.sum_us / n as f64 / 1000.0
        }
    }

    /// 99th percentile, ms.
    pub fn p99_ms(&self) -> f64 {
        self.histogram.quantile(0.99) / 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_uniform_ramp_match_the_order_statistics() {
        // 1, 2, …, 1000 mm: the 95th percentile is 950 mm, the median 500 mm.
        let mut h = Histogram::new(1.0, 2000);
        for v in 1..=1000 {
            h.push(f64::from(v) - 0.5);
        }
        assert_eq!(h.quantile(0.95), 950.0);
        assert_eq!(h.quantile(0.5), 500.0);
        assert_eq!(h.count(), 1000);
    }

    #[test]
    fn overflowing_values_report_the_maximum() {
        let mut h = Histogram::new(1.0, 10);
        h.push(1.5);
        h.push(50.0);
        assert_eq!(h.quantile(1.0), 50.0);
        assert_eq!(h.max(), 50.0);
    }

    #[test]
    fn rmse_of_a_constant_and_of_a_3_4_pair() {
        let mut e = ErrorStats::default();
        e.push(3.0);
        e.push(4.0);
        // sqrt((9 + 16) / 2)
        assert!((e.rmse_m() - 12.5_f64.sqrt()).abs() < 1e-12);
        assert_eq!(e.max_m(), 4.0);
    }

    #[test]
    fn latency_mean_and_tail_in_milliseconds() {
        let mut l = LatencyStats::default();
        for _ in 0..99 {
            l.push_us(3000);
        }
        l.push_us(9000);
        assert!((l.mean_ms() - 3.06).abs() < 1e-9);
        assert!(
            (l.p99_ms() - 3.01).abs() < 1e-9,
            "p99 within one 10 µs bin of 3 ms"
        );
    }
}
