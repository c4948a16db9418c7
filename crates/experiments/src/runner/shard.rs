//! `--shard I/N`: a deterministic split of a plan's jobs, balanced by their estimated cost and
//! kept together by model.
//!
//! Every shard computes the same split from the plan alone. Jobs go one by one, in decreasing
//! estimated cost (ties by plan order; a model's input jobs before every codec point), to the
//! shard where they would finish first: the
//! longest-processing-time-first rule (Graham 1969), with one addition for sweeps whose codec
//! points share a model's inputs (`rd`). A point placed on a shard that holds none of its
//! model's jobs yet is charged that model's input cost too, because that shard has to build
//! (or at best read) the inputs itself. So a model's points stay with the shard that builds its
//! inputs unless another shard is idle enough to pay for building them a second time. Without
//! shared inputs (every other experiment) it is plain LPT, whose makespan is at most 4/3 of the
//! optimum.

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

/// One job as the split sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// Estimated cost of the job itself.
    pub cost: f64,
    /// The group whose inputs it shares (the model), an index.
    pub group: usize,
    /// Whether it reads its group's shared inputs (a codec point); the group's own input job
    /// and every job of the other experiments do not.
    pub uses_inputs: bool,
}

/// The shard of each job (by position in `costs`) when split into `count` shards, for jobs
/// that share nothing: plain LPT.
pub fn assign(costs: &[f64], count: usize) -> Vec<usize> {
    let loads: Vec<Load> = costs
        .iter()
        .enumerate()
        .map(|(i, &cost)| Load {
            cost,
            group: i,
            uses_inputs: false,
        })
        .collect();
    assign_grouped(&loads, count)
}

/// The shard of each of a plan's jobs when split into `count` shards; a codec point's group is
/// its model, and its model's input cost is the cost of that model's jobs that are no point.
pub fn assign_jobs(jobs: &[super::Job], count: usize) -> Vec<usize> {
    let mut names: Vec<String> = Vec::new();
    let loads: Vec<Load> = jobs
        .iter()
        .map(|j| {
            let name = j.model.to_string();
            let group = match names.iter().position(|n| *n == name) {
                Some(g) => g,
                None => {
                    names.push(name);
                    names.len() - 1
                }
            };
            Load {
                cost: j.cost,
                group,
                uses_inputs: j.point.is_some(),
            }
        })
        .collect();
    assign_grouped(&loads, count)
}

/// The split itself (see the module docs). A NaN or negative estimate counts as 0.
pub fn assign_grouped(jobs: &[Load], count: usize) -> Vec<usize> {
    let count = count.max(1);
    let key = |c: f64| if c.is_finite() && c > 0.0 { c } else { 0.0 };
    let groups = jobs.iter().map(|j| j.group + 1).max().unwrap_or(0);
    // What building a group's inputs costs: its jobs that are not points.
    let mut setup = vec![0.0f64; groups];
    for j in jobs.iter().filter(|j| !j.uses_inputs) {
        setup[j.group] += key(j.cost);
    }
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    // Input jobs first, so that points find their model's shard; each kind in decreasing
    // cost, stable: ties keep plan order.
    order.sort_by(|&a, &b| {
        let (ja, jb) = (jobs[a], jobs[b]);
        ja.uses_inputs
            .cmp(&jb.uses_inputs)
            .then(key(jb.cost).total_cmp(&key(ja.cost)))
    });
    let mut load = vec![0.0f64; count];
    let mut holds = vec![false; count * groups];
    let mut shard_of = vec![0usize; jobs.len()];
    for i in order {
        let j = jobs[i];
        let finish = |s: usize| {
            let extra = if j.uses_inputs && !holds[s * groups + j.group] {
                setup[j.group]
            } else {
                0.0
            };
            load[s] + key(j.cost) + extra
        };
        // The earliest finish; ties to the lowest index.
        let best = (1..count).fold(0, |b, s| if finish(s) < finish(b) { s } else { b });
        load[best] = finish(best);
        holds[best * groups + j.group] = true;
        shard_of[i] = best;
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
    #[test]
    fn points_stay_with_the_shard_that_builds_their_inputs() {
        // Two models, each an input job of cost 10 and four points of cost 2: 36 in all.
        let mut jobs = Vec::new();
        for group in 0..2 {
            jobs.push(Load {
                cost: 10.0,
                group,
                uses_inputs: false,
            });
            for _ in 0..4 {
                jobs.push(Load {
                    cost: 2.0,
                    group,
                    uses_inputs: true,
                });
            }
        }
        let s = assign_grouped(&jobs, 2);
        // Each model's points on the shard of its input job: 18 / 18, no input built twice.
        for g in 0..2 {
            let home = s[g * 5];
            assert!(s[g * 5..g * 5 + 5].iter().all(|&x| x == home), "{s:?}");
        }
        assert_ne!(s[0], s[5]);
        // Plain LPT on the same costs ignores the models and splits a model's points.
        let plain = assign(&jobs.iter().map(|j| j.cost).collect::<Vec<_>>(), 2);
        let split = (0..2).any(|g| {
            let home = plain[g * 5];
            plain[g * 5..g * 5 + 5].iter().any(|&x| x != home)
        });
        assert!(split, "{plain:?}");
        // One model and two shards: a point moves to the idle shard only when that shard can
        // build the inputs and still finish first (input 1, points 4 x 3: 13 on one shard,
        // or 7 + 1 + 6 = 7 and 7 split).
        let mut one = vec![Load {
            cost: 1.0,
            group: 0,
            uses_inputs: false,
        }];
        one.extend((0..4).map(|_| Load {
            cost: 3.0,
            group: 0,
            uses_inputs: true,
        }));
        let s = assign_grouped(&one, 2);
        assert!(s.contains(&0) && s.contains(&1), "{s:?}");
    }
}
