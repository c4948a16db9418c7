//! `--shard I/N`: a deterministic split of a plan's jobs, balanced by their estimated cost.
//!
//! Every shard computes the same split from the plan alone: jobs in decreasing estimated cost
//! (ties by plan order) go one by one to the shard with the least estimated load so far (ties
//! to the lowest index), the longest-processing-time-first rule, whose makespan is at most
//! 4/3 of the optimum (Graham 1969).

use anyhow::{Result, bail};
use std::fmt;
use std::str::FromStr;

/// Shard `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// The number of shards, at least 1.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = anyhow::Error;

    fn from_str(text: &str) -> Result<Self> {
        let expected = "expected I/N with 0 <= I < N, e.g. 0/3";
        let Some((i, n)) = text.split_once('/') else {
            bail!("--shard {text:?}: {expected}");
        };
        let (Ok(index), Ok(count)) = (i.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            bail!("--shard {text:?}: I and N must be whole numbers; {expected}");
        };
        if count == 0 {
            bail!("--shard {text:?}: N must be at least 1; {expected}");
        }
        if index >= count {
            bail!("--shard {text:?}: I = {index} is not below N = {count}; {expected}");
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The shard of each job (by position in `costs`) when split into `count` shards.
pub fn assign(costs: &[f64], count: usize) -> Vec<usize> {
    let count = count.max(1);
    let mut order: Vec<usize> = (0..costs.len()).collect();
    // Decreasing cost; a NaN or negative estimate counts as 0. Stable: ties keep plan order.
    let key = |i: usize| {
        let c = costs[i];
        if c.is_finite() && c > 0.0 { c } else { 0.0 }
    };
    order.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
    let mut load = vec![0.0f64; count];
    let mut shard_of = vec![0usize; costs.len()];
    for i in order {
        let (best, _) = load
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |(bi, bl), (s, &l)| {
                    if l < bl { (s, l) } else { (bi, bl) }
                },
            );
        shard_of[i] = best;
        load[best] += key(i);
    }
    shard_of
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_refuses_shards() {
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
        for bad in ["0/0", "3/3", "x/2", "-1/2", "1", "1/2/3", ""] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(&format!("{bad:?}")), "{bad}: {e}");
            assert!(e.contains("expected I/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn split_is_balanced_complete_and_deterministic() {
        let costs = [5.0, 1.0, 4.0, 3.0, 3.0, 2.0, 2.0];
        let s = assign(&costs, 3);
        assert_eq!(s, assign(&costs, 3));
        let mut load = [0.0; 3];
        for (i, &sh) in s.iter().enumerate() {
            load[sh] += costs[i];
        }
        // 20 in all: LPT gives 7 / 7 / 6 here (optimum 7).
        let max = load.iter().cloned().fold(0.0, f64::max);
        assert_eq!(max, 7.0, "{load:?}");
        assert_eq!(load.iter().sum::<f64>(), 20.0);
        // One shard takes everything; more shards than jobs leaves some empty.
        assert!(assign(&costs, 1).iter().all(|&x| x == 0));
        let wide = assign(&[1.0, 1.0], 4);
        assert_eq!(wide, vec![0, 1]);
    }
}
