//! Clustering in the reduced space: k-means++ seeding, Lloyd iterations, then local-PCA
//! iterations (each cluster's PCA refitted, every texel reassigned to the cluster whose PCA
//! reconstructs it with the least squared error). Everything here is f64 on the
//! `texels × r` matrix of reduced coordinates (row-major), deterministic for a seed.

use crate::linalg::{LinalgError, eigen_desc, gemm_f64};
use btf_core::rng::SplitMix64;
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

/// Texels per parallel task of the assignment steps.
const TASK: usize = 1024;

/// The PCA of one cluster in the reduced space.
#[derive(Debug, Clone)]
pub struct ReducedPca {
    /// Mean (`r`).
    pub mean: Vec<f64>,
    /// Components as rows (`k × r`, orthonormal; rows past the active ones are a completion).
    pub basis: Mat<f64>,
    /// Components whose eigenvalue is above the noise floor (the ones reassignment uses).
    pub active: usize,
}

/// The outcome of [`cluster`].
#[derive(Debug, Clone)]
pub struct Clustering {
    /// Cluster of every texel.
    pub assignment: Vec<u32>,
    /// The reduced-space PCA of every cluster for the final assignment.
    pub pcas: Vec<ReducedPca>,
    /// Texels that changed cluster in each local-PCA iteration run.
    pub moved: Vec<usize>,
}

/// Clusters the rows of `x` (`n × r`, row-major) into `clusters` groups (`clusters ≤ n`) with
/// `k`-component PCAs: k-means++ seeding from `seed`, `kmeans_iterations` Lloyd steps, then at
/// most `iterations` local-PCA steps (stopping when no texel moves).
pub fn cluster(
    x: &[f64],
    r: usize,
    clusters: usize,
    k: usize,
    kmeans_iterations: usize,
    iterations: usize,
    seed: u64,
) -> Result<Clustering, LinalgError> {
    let n = x.len() / r.max(1);
    assert!(clusters >= 1 && clusters <= n.max(1), "clusters ≤ texels");
    let energy: f64 = x.iter().map(|v| v * v).sum();
    // Eigenvalues below this are numerical noise: their components take no part in
    // reassignment (a singleton cluster's PCA reconstructs nothing but its mean).
    let floor = 1e-12 * energy.max(f64::MIN_POSITIVE);
    let mut assignment = kmeans_pp(x, r, clusters, seed);
    for _ in 0..kmeans_iterations {
        let centers = means(x, r, &assignment, clusters);
        let (next, err) = assign(x, r, &assignment, clusters, |t, c| {
            dist2(row(x, r, t), &centers[c * r..(c + 1) * r])
        });
        let changed = next != assignment;
        assignment = next;
        reseed_empty(&mut assignment, &err, clusters);
        if !changed {
            break;
        }
    }
    let mut moved = Vec::new();
    let mut pcas = fit_all(x, r, &assignment, clusters, k, floor)?;
    for _ in 0..iterations {
        let (next, err) = reassign_by_pca(x, r, &assignment, &pcas);
        let mut count = next.iter().zip(&assignment).filter(|(a, b)| a != b).count();
        assignment = next;
        count += reseed_empty(&mut assignment, &err, clusters);
        moved.push(count);
        if count == 0 {
            break;
        }
        pcas = fit_all(x, r, &assignment, clusters, k, floor)?;
    }
    Ok(Clustering {
        assignment,
        pcas,
        moved,
    })
}

fn row(x: &[f64], r: usize, t: usize) -> &[f64] {
    &x[t * r..(t + 1) * r]
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum()
}

/// k-means++ seeding (Arthur and Vassilvitskii 2007) as an assignment to the nearest seed.
/// Seeds are distinct texels; when every remaining distance is 0, the lowest unused texel.
fn kmeans_pp(x: &[f64], r: usize, clusters: usize, seed: u64) -> Vec<u32> {
    let n = x.len() / r.max(1);
    let mut rng = SplitMix64::new(btf_core::rng::mix64(seed ^ 0x6c70_6361));
    let mut used = vec![false; n];
    let first = (rng.next_u64() % n as u64) as usize;
    used[first] = true;
    let mut best: Vec<f64> = (0..n)
        .map(|t| dist2(row(x, r, t), row(x, r, first)))
        .collect();
    let mut nearest = vec![0u32; n];
    for c in 1..clusters {
        let total: f64 = best
            .iter()
            .zip(&used)
            .filter(|(_, u)| !**u)
            .map(|(d, _)| d)
            .sum();
        let mut pick = None;
        if total > 0.0 {
            let mut target = rng.uniform() * total;
            for t in 0..n {
                if used[t] || best[t] <= 0.0 {
                    continue;
                }
                target -= best[t];
                pick = Some(t);
                if target < 0.0 {
                    break;
                }
            }
        }
        let s = pick.unwrap_or_else(|| used.iter().position(|u| !u).expect("clusters ≤ texels"));
        used[s] = true;
        let sr = row(x, r, s).to_vec();
        for t in 0..n {
            let d = dist2(row(x, r, t), &sr);
            if d < best[t] || t == s {
                best[t] = d;
                nearest[t] = c as u32;
            }
        }
    }
    nearest
}

/// Cluster means (`clusters × r`, row-major; zero for an empty cluster).
fn means(x: &[f64], r: usize, assignment: &[u32], clusters: usize) -> Vec<f64> {
    let mut m = vec![0.0f64; clusters * r];
    let mut count = vec![0usize; clusters];
    for (t, &c) in assignment.iter().enumerate() {
        let c = c as usize;
        count[c] += 1;
        for (a, b) in m[c * r..(c + 1) * r].iter_mut().zip(row(x, r, t)) {
            *a += b;
        }
    }
    for c in 0..clusters {
        if count[c] > 0 {
            for a in &mut m[c * r..(c + 1) * r] {
                *a /= count[c] as f64;
            }
        }
    }
    m
}

/// Assigns every texel to the cluster of least `cost(t, c)`, keeping its current cluster on
/// ties; returns the assignment and each texel's cost under it.
fn assign(
    x: &[f64],
    r: usize,
    current: &[u32],
    clusters: usize,
    cost: impl Fn(usize, usize) -> f64 + Sync,
) -> (Vec<u32>, Vec<f64>) {
    let n = x.len() / r.max(1);
    let mut next = vec![0u32; n];
    let mut err = vec![0.0f64; n];
    next.par_chunks_mut(TASK)
        .zip(err.par_chunks_mut(TASK))
        .enumerate()
        .for_each(|(b, (next, err))| {
            for (i, (a, e)) in next.iter_mut().zip(err.iter_mut()).enumerate() {
                let t = b * TASK + i;
                let mut best = current[t] as usize;
                let mut best_cost = cost(t, best);
                for c in 0..clusters {
                    let e = cost(t, c);
                    if e < best_cost {
                        best = c;
                        best_cost = e;
                    }
                }
                *a = best as u32;
                *e = best_cost;
            }
        });
    (next, err)
}

/// Gives every empty cluster the texel of largest error among clusters with two or more
/// members (lowest index on ties); returns how many texels moved.
fn reseed_empty(assignment: &mut [u32], err: &[f64], clusters: usize) -> usize {
    let mut count = vec![0usize; clusters];
    for &c in assignment.iter() {
        count[c as usize] += 1;
    }
    let mut moved = 0;
    let mut taken = vec![false; assignment.len()];
    for c in 0..clusters {
        if count[c] > 0 {
            continue;
        }
        let mut pick: Option<usize> = None;
        for t in 0..assignment.len() {
            if taken[t] || count[assignment[t] as usize] < 2 {
                continue;
            }
            if pick.is_none_or(|p| err[t] > err[p]) {
                pick = Some(t);
            }
        }
        let Some(t) = pick else { break };
        count[assignment[t] as usize] -= 1;
        assignment[t] = c as u32;
        count[c] = 1;
        taken[t] = true;
        moved += 1;
    }
    moved
}

/// The reduced-space PCA of every cluster.
fn fit_all(
    x: &[f64],
    r: usize,
    assignment: &[u32],
    clusters: usize,
    k: usize,
    floor: f64,
) -> Result<Vec<ReducedPca>, LinalgError> {
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); clusters];
    for (t, &c) in assignment.iter().enumerate() {
        members[c as usize].push(t);
    }
    members
        .par_iter()
        .map(|m| fit_one(x, r, m, k, floor))
        .collect()
}

/// Mean and top-`k` eigenvectors of the scatter of the rows `members` of `x`.
pub fn fit_one(
    x: &[f64],
    r: usize,
    members: &[usize],
    k: usize,
    floor: f64,
) -> Result<ReducedPca, LinalgError> {
    let mut mean = vec![0.0f64; r];
    for &t in members {
        for (a, b) in mean.iter_mut().zip(row(x, r, t)) {
            *a += b;
        }
    }
    if !members.is_empty() {
        for a in &mut mean {
            *a /= members.len() as f64;
        }
    }
    let c = Mat::<f64>::from_fn(members.len(), r, |i, j| x[members[i] * r + j] - mean[j]);
    let g = gemm_f64(c.transpose(), c.as_ref(), Par::Seq);
    let (values, vectors) = eigen_desc(g.as_ref(), "reduced-space scatter matrix")?;
    let k = k.min(r);
    let basis = Mat::<f64>::from_fn(k, r, |q, j| vectors[(j, q)]);
    let active = values[..k].iter().take_while(|&&v| v > floor).count();
    Ok(ReducedPca {
        mean,
        basis,
        active,
    })
}

/// Reassignment by PCA reconstruction error: `‖x − m_c‖² − ‖B_c (x − m_c)‖²` over the active
/// components of every cluster (projections by one f64 product of all texels with all bases).
fn reassign_by_pca(
    x: &[f64],
    r: usize,
    current: &[u32],
    pcas: &[ReducedPca],
) -> (Vec<u32>, Vec<f64>) {
    let offsets: Vec<usize> = pcas
        .iter()
        .scan(0, |o, p| {
            let at = *o;
            *o += p.active;
            Some(at)
        })
        .collect();
    let total: usize = pcas.iter().map(|p| p.active).sum();
    let all = Mat::<f64>::from_fn(r, total, |j, col| {
        let c = offsets.partition_point(|&o| o <= col) - 1;
        pcas[c].basis[(col - offsets[c], j)]
    });
    // Projections of every texel on every basis, in row blocks of TASK texels (each product
    // sequential, so the result does not depend on the thread count).
    let proj: Vec<Mat<f64>> = x
        .par_chunks(TASK * r)
        .map(|rows| {
            let xm = MatRef::from_row_major_slice(rows, rows.len() / r, r);
            gemm_f64(xm, all.as_ref(), Par::Seq)
        })
        .collect();
    // B_c m_c per cluster and component.
    let bm: Vec<f64> = (0..total)
        .map(|col| {
            let c = offsets.partition_point(|&o| o <= col) - 1;
            (0..r).map(|j| all[(j, col)] * pcas[c].mean[j]).sum()
        })
        .collect();
    assign(x, r, current, pcas.len(), |t, c| {
        let p = &pcas[c];
        let mut e = dist2(row(x, r, t), &p.mean);
        for q in offsets[c]..offsets[c] + p.active {
            let y = proj[t / TASK][(t % TASK, q)] - bm[q];
            e -= y * y;
        }
        e.max(0.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_lines_are_separated_by_local_pca_where_k_means_fails() {
        // A horizontal line (s, 0), s ∈ [−5, 5], and a vertical one (8, s): k-means gives the
        // right end of the first line to the second's centre; local PCA with one component
        // each puts every point on its own line.
        let mut x = Vec::new();
        for i in 0..40 {
            let s = (i as f64 - 19.5) / 4.0;
            x.extend([s, 0.01 * (i % 3) as f64]);
            x.extend([8.0 + 0.01 * (i % 2) as f64, s]);
        }
        let wrong = |c: &Clustering| {
            (0..80)
                .filter(|&t| (c.assignment[t] == c.assignment[0]) != (t % 2 == 0))
                .count()
        };
        let kmeans = cluster(&x, 2, 2, 1, 8, 0, 7).unwrap();
        assert!(
            wrong(&kmeans) > 0,
            "k-means alone already separates the lines"
        );
        let local = cluster(&x, 2, 2, 1, 8, 16, 7).unwrap();
        assert_eq!(wrong(&local), 0, "{:?}", local.assignment);
        assert!(
            local.moved[0] > 0 && local.moved.last() == Some(&0),
            "{:?}",
            local.moved
        );
    }

    #[test]
    fn as_many_clusters_as_points_gives_singletons_even_with_duplicates() {
        let x = vec![0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 2.0];
        let c = cluster(&x, 2, 5, 1, 4, 8, 3).unwrap();
        let mut seen = c.assignment.clone();
        seen.sort();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
        let z = vec![0.0; 12];
        let c = cluster(&z, 3, 4, 2, 4, 8, 3).unwrap();
        let mut seen = c.assignment.clone();
        seen.sort();
        assert_eq!(seen, vec![0, 1, 2, 3]);
    }
}
