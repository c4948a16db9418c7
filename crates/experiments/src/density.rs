//! `experiments inspect`'s sampling figures: how many Flat-BTF texels each reference texel of
//! each view gets under a parameterization ([`btf_synth::texel_density`]), per view ring and
//! over all views, the Flat-BTF resolution M at which half and 90 % of them get one, and the
//! share of Flat-BTF texels at M = N that no view of the ring (or of all) sees.

use anyhow::{Context, Result};
use btf_core::Direction;
use btf_synth::parallax::DecodedTile;
use btf_synth::texel_density::{TexelDensity, texels_per_sample};
use btf_synth::vdim::VdimParams;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The figures of one set of views: the distribution of q and which Flat-BTF texels some view
/// of the set sees.
pub struct ViewSet {
    /// q over the set's reference texels.
    pub density: TexelDensity,
    /// Per Flat-BTF texel (M = N): seen by some view of the set.
    seen: Vec<bool>,
}

impl ViewSet {
    /// The share of Flat-BTF texels (M = N) that no view of the set sees: texels spent on
    /// surface these views never show.
    pub fn unseen(&self) -> f64 {
        self.seen.iter().filter(|&&s| !s).count() as f64 / self.seen.len().max(1) as f64
    }
}

/// A [`ViewSet`] being gathered: the values of q unsorted (sorted once, at the end).
struct Gathering {
    q: Vec<Option<f32>>,
    seen: Vec<bool>,
}

impl Gathering {
    fn new(n: usize) -> Self {
        Gathering {
            q: Vec::new(),
            seen: vec![false; n * n],
        }
    }

    fn add(&mut self, q: &[Option<f32>], seen: &[bool]) {
        self.q.extend_from_slice(q);
        for (a, &b) in self.seen.iter_mut().zip(seen) {
            *a |= b;
        }
    }

    fn finish(self, n: usize) -> ViewSet {
        ViewSet {
            density: TexelDensity::new(n, self.q),
            seen: self.seen,
        }
    }
}

/// The figures of one parameterization: per view ring (θ in degrees) and over all views.
pub struct DensityReport {
    /// The parameterization's name.
    pub name: String,
    /// Per ring, ascending θ.
    pub rings: Vec<(f64, ViewSet)>,
    /// Over every view.
    pub all: ViewSet,
}

/// The figures of a parameterized tile (`tile.uv`, its geometry image at M = N, its scene) for
/// the reference views `views` at N = M with `spp` × `spp` VDIM rays per texel (as table1's
/// `vdim_spp`). The VDIM and the visibility mask of a view share one caster
/// ([`DecodedTile::maps`], the decoder's path).
pub fn measure(
    tile: &DecodedTile,
    name: &str,
    views: &[Direction],
    spp: usize,
) -> Result<DensityReport> {
    let n = tile.gi.resolution;
    let (maps, masks) = tile
        .maps(views, VdimParams::new(n, spp))
        .with_context(|| format!("VDIMs and masks of {name}"))?;
    let mut rings: BTreeMap<i64, (f64, Gathering)> = BTreeMap::new();
    let mut all = Gathering::new(n);
    for (view, seen) in maps.iter().zip(&masks) {
        let q = texels_per_sample(view, n)?;
        let theta = view.direction.theta.to_degrees();
        let key = (theta * 100.0).round() as i64;
        rings
            .entry(key)
            .or_insert_with(|| (theta, Gathering::new(n)))
            .1
            .add(&q, seen);
        all.add(&q, seen);
    }
    Ok(DensityReport {
        name: name.to_string(),
        rings: rings
            .into_values()
            .map(|(theta, g)| (theta, g.finish(n)))
            .collect(),
        all: all.finish(n),
    })
}

/// The CSV header of [`csv_rows`].
pub const CSV_HEADER: &str = "parameterization,theta,samples,q_p10,q_median,undersampled_at_n,\
                              undersampled_at_2n,m_for_half,m_for_90pct,unseen_texels";

fn csv_line(out: &mut String, name: &str, theta: &str, set: &ViewSet) {
    let d = &set.density;
    let n = d.m;
    let _ = writeln!(
        out,
        "{name},{theta},{},{:.6},{:.6},{:.6},{:.6},{:.1},{:.1},{:.6}",
        d.len(),
        d.quantile(0.1),
        d.quantile(0.5),
        d.share_undersampled(n),
        d.share_undersampled(2 * n),
        d.resolution_for(0.5),
        d.resolution_for(0.9),
        set.unseen()
    );
}

/// One CSV line per ring and one (`theta` = `all`) over every view, of each report.
pub fn csv_rows(reports: &[DensityReport]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for r in reports {
        for (theta, d) in &r.rings {
            csv_line(&mut out, &r.name, &format!("{theta:.2}"), d);
        }
        csv_line(&mut out, &r.name, "all", &r.all);
    }
    out
}

/// The printed table: per parameterization, the figures over all views and per ring.
pub fn text(reports: &[DensityReport], n: usize) -> String {
    let mut out = format!(
        "Flat-BTF texels per reference texel q at M = N = {n} (M = 2N has 4q), share with \
         q < 1, the M at which 50 % / 90 % of the reference texels get one texel, and the \
         share of Flat-BTF texels (M = N) no view sees:\n"
    );
    for r in reports {
        let line = |out: &mut String, label: &str, set: &ViewSet| {
            let d = &set.density;
            let _ = writeln!(
                out,
                "  {:<8} {label:<9} median q {:>6.3}  q < 1: {:>5.1} % at N, {:>5.1} % at 2N  \
                 M for 50 % {:>7.1}, for 90 % {:>7.1}  texels unseen {:>5.1} %",
                r.name,
                d.quantile(0.5),
                100.0 * d.share_undersampled(n),
                100.0 * d.share_undersampled(2 * n),
                d.resolution_for(0.5),
                d.resolution_for(0.9),
                100.0 * set.unseen()
            );
        };
        line(&mut out, "all views", &r.all);
        for (theta, d) in &r.rings {
            line(&mut out, &format!("θ {theta:.0}°"), d);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_meso::models::{Model, ModelParams, build};
    use btf_synth::Scene;

    #[test]
    fn stretch_gives_pulli_walls_texels_mvc_leaves_without() {
        // Pulli's tall knit loops get little MVC parameter area (area stretch up to 22), so
        // at grazing views more of its reference texels are undersampled under MVC than under
        // stretch; at θ = 0 MVC, close to the projection, undersamples less.
        let tile = build(
            Model::Pulli,
            &ModelParams {
                resolution: 32,
                seed: 1,
            },
        )
        .unwrap();
        let mvc = btf_param::mvc::mean_value(&tile.mesh).unwrap();
        let stretch = btf_param::ParamMethod::Stretch(btf_param::StretchParams::default())
            .parameterize(&tile.mesh)
            .unwrap();
        let views = [
            Direction::from_degrees(0.0, 0.0),
            Direction::from_degrees(75.0, 30.0),
        ];
        let n = 48;
        let tile_of = |p: &btf_param::Parameterization| DecodedTile {
            uv: p.uv.clone(),
            gi: btf_param::geometry_image::geometry_image(
                &tile.mesh,
                p,
                &tile.material.albedo,
                n,
                1,
            )
            .unwrap(),
            scene: Scene::new(&tile.mesh, tile.material.clone()).unwrap(),
        };
        let a = measure(&tile_of(&mvc), "mvc", &views, 1).unwrap();
        let b = measure(&tile_of(&stretch), "stretch", &views, 1).unwrap();
        assert_eq!(a.rings.len(), 2);
        let (top_a, top_b) = (&a.rings[0].1.density, &b.rings[0].1.density);
        let (low_a, low_b) = (&a.rings[1].1.density, &b.rings[1].1.density);
        assert!(top_a.share_undersampled(n) < top_b.share_undersampled(n));
        assert!(low_a.quantile(0.1) < low_b.quantile(0.1));
        // A height field shows all of itself from straight above (but for its vertical
        // walls); at θ = 75° it hides the far side of every bump.
        for r in [&a, &b] {
            assert!(r.rings[0].1.unseen() < 0.02, "{}", r.rings[0].1.unseen());
            assert!(r.rings[1].1.unseen() > 0.1, "{}", r.rings[1].1.unseen());
            assert!(r.all.unseen() <= r.rings[0].1.unseen());
        }
        let csv = csv_rows(&[a, b]);
        assert_eq!(csv.lines().count(), 1 + 2 * 3);
        assert!(csv.lines().nth(3).unwrap().starts_with("mvc,all,"));
    }
}
