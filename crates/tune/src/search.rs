//! The objective and the search: leave-one-out mAP of a weighted sum of
//! per-level, per-family squared distances, maximised by a compass search
//! on the weights (one weight at a time, steps shrinking).
//!
//! The full-body elastic match sums frame distances `d = √(Σ w_l u_f
//! d_lf²)` along one path. Its stand-in here, `D = √(Σ w_l u_f D_lf²)`
//! from the per-level, per-family matches `D_lf` (each with its own path),
//! is what makes tuning cheap: the `D_lf` are computed once and any weights
//! are a weighted sum. On the real sets the two rank alike (mAP 0.728 vs
//! 0.728 on bandai-namco-1, 0.920 vs 0.921 on hdm05-train with equal
//! weights; docs/retrieval.md), and `tune` reports the true body match of
//! the weights it picks beside the stand-in's figures.

use motion_model::Level;
use rayon::prelude::*;

/// One level's matrix restricted to one family: squared distances, row
/// major, `n × n`, in f32 (half the memory; the ranking sums them in f64).
#[derive(Clone, Debug)]
pub struct Component {
    pub level: Level,
    pub family: String,
    pub sq: Vec<f32>,
}

/// Every component of one match setting over the same `n` motions.
#[derive(Clone, Debug)]
pub struct Components {
    pub n: usize,
    pub comps: Vec<Component>,
}

/// Level weights (Eq. 3 and 7) and family weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    pub levels: [f64; 5],
    pub families: Vec<(String, f64)>,
}

impl Weights {
    /// Weight 1 for every level and for each of `families`.
    pub fn equal(families: &[String]) -> Self {
        Weights { levels: [1.0; 5], families: families.iter().map(|f| (f.clone(), 1.0)).collect() }
    }

    fn coef(&self, c: &Component) -> f64 {
        let u = self.families.iter().find(|(f, _)| *f == c.family).map_or(0.0, |(_, u)| *u);
        self.levels[c.level.index()] * u
    }

    /// Scaled so that the largest level weight and the largest family
    /// weight are 1 (the ranking does not depend on a common factor).
    pub fn normalised(&self) -> Self {
        let lm = self.levels.iter().cloned().fold(0.0, f64::max);
        let fm = self.families.iter().map(|(_, u)| *u).fold(0.0, f64::max);
        Weights {
            levels: self.levels.map(|w| if lm > 0.0 { w / lm } else { w }),
            families: self.families.iter().map(|(f, u)| (f.clone(), if fm > 0.0 { u / fm } else { *u })).collect(),
        }
    }

    fn get(&self, p: usize) -> f64 {
        if p < 5 {
            self.levels[p]
        } else {
            self.families[p - 5].1
        }
    }

    fn with(&self, p: usize, v: f64) -> Self {
        let mut w = self.clone();
        if p < 5 {
            w.levels[p] = v;
        } else {
            w.families[p - 5].1 = v;
        }
        w
    }
}

/// How rankings are scored: as `retrieve` ranks with an index built with
/// `indextree build --density D --diffusion K` (0: off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ranking {
    pub density: usize,
    pub diffusion: usize,
}

impl Ranking {
    /// By the distance itself.
    pub const PLAIN: Ranking = Ranking { density: 0, diffusion: 0 };
    /// The index's defaults.
    pub const DEFAULT: Ranking = Ranking {
        density: indextree::density::DEFAULT_DENSITY_K,
        diffusion: indextree::diffusion::DEFAULT_DIFFUSION_K,
    };
}

/// Mean average precision of every query in `queries` ranked against the
/// motions of `library` (itself left out), relevant = same label, by the
/// weighted distance, as `retrieve` ranks by `ranking`: each library
/// motion's distance divided by its density divisor (`indextree::density`)
/// and the head re-ranked by diffusion (`indextree::diffusion`), both
/// from the neighbour lists among `library`, the query left out. Queries
/// with nothing relevant in `library` do not count; `None` when none
/// counts. Reads only the `queries × library` and `library × library`
/// entries of the matrices. One weighting: [`Objective`] scores many.
pub fn map_of(
    c: &Components,
    w: &Weights,
    labels: &[Option<String>],
    queries: &[usize],
    library: &[usize],
    ranking: Ranking,
) -> Option<f64> {
    Objective::new(c, labels, queries, library, ranking).map(w)
}

/// [`map_of`] of one set of queries and library for weighting after
/// weighting, its distance table's memory kept between them (a fresh
/// table of 2 000 × 2 000 motions is 32 MB of newly mapped pages each
/// time: an eighth of `tune`'s time went to page faults).
pub struct Objective<'a> {
    c: &'a Components,
    /// Each motion's label as a number.
    class: Vec<Option<usize>>,
    queries: &'a [usize],
    /// Ascending motion ids, so that positions break ties as ids do.
    library: Vec<usize>,
    ranking: Ranking,
    table: Table,
}

impl<'a> Objective<'a> {
    pub fn new(
        c: &'a Components,
        labels: &[Option<String>],
        queries: &'a [usize],
        library: &[usize],
        ranking: Ranking,
    ) -> Self {
        let mut library = library.to_vec();
        library.sort_unstable();
        let table = Table { row_of: Vec::new(), width: 0, d: Vec::new() };
        Objective { c, class: classes(labels), queries, library, ranking, table }
    }

    /// The mAP of weighting `w` ([`map_of`]).
    pub fn map(&mut self, w: &Weights) -> Option<f64> {
        let (queries, library) = (self.queries, &self.library);
        self.table.fill(self.c, w, queries, library);
        let graph = Graph::new(library, &self.table, self.ranking);
        let class: Vec<Option<usize>> = library.iter().map(|&j| self.class[j]).collect();
        let aps: Vec<Option<f64>> = queries
            .par_iter()
            .map(|&q| self.class[q].and_then(|label| query_ap(q, label, &self.table, &class, &graph)))
            .collect();
        let counted: Vec<f64> = aps.into_iter().flatten().collect();
        (!counted.is_empty()).then(|| counted.iter().sum::<f64>() / counted.len() as f64)
    }
}

/// A library position with its scaled distance to a query, as one integer
/// that orders as the ranking does: the distance's total order (that of
/// `f64::total_cmp`) in the high half, the position (ascending ids) in the
/// low half. Integer comparisons are most of a ranking's cost.
type Ranked = u128;

fn ranked(d: f64, p: usize) -> Ranked {
    let b = d.to_bits() as i64;
    let total = (b ^ (((b >> 63) as u64) >> 1) as i64) as u64 ^ (1 << 63);
    (u128::from(total) << 64) | p as u128
}

fn position(r: Ranked) -> usize {
    r as u64 as usize
}

/// Query `q`'s average precision over the library (itself left out), its
/// relevant motions those of class `label` (`class`: by library
/// position), as `retrieve::eval::average_precision` of the whole ranking
/// — the same terms summed in rank order, so the same bits — without
/// sorting the whole ranking: only the diffusion's seeds are sorted, the
/// head is re-ranked, and each relevant motion after it is placed by
/// counting the others before it (a ranking of thousands is the
/// objective's largest cost otherwise). `None` if nothing is relevant.
fn query_ap(q: usize, label: usize, table: &Table, class: &[Option<usize>], graph: &Graph) -> Option<f64> {
    let dist = table.row(q);
    let out = graph.left_out(q);
    let mut row = graph.scaled(dist, out);
    let head = graph.head(&mut row, |p| dist[p], out);
    let relevant = |p: usize| class[p] == Some(label);
    let mut in_head = vec![false; class.len()];
    head.iter().for_each(|&p| in_head[p] = true);
    let after = |r: &&Ranked| !in_head[position(**r)];
    let mut rel: Vec<Ranked> = row.iter().filter(after).filter(|r| relevant(position(**r))).copied().collect();
    rel.sort_unstable();
    // before[j]: the others ranked between relevant j − 1 and j.
    let mut before = vec![0usize; rel.len() + 1];
    for o in row.iter().filter(after).filter(|r| !relevant(position(**r))) {
        before[rel.partition_point(|r| r < o)] += 1;
    }
    let (mut hits, mut sum) = (0usize, 0.0);
    let mut add = |rank: usize| {
        hits += 1;
        sum += hits as f64 / rank as f64;
    };
    head.iter().enumerate().filter(|(_, &p)| relevant(p)).for_each(|(i, _)| add(i + 1));
    let mut rank = head.len();
    for b in &before[..rel.len()] {
        rank += b + 1;
        add(rank);
    }
    (hits > 0).then(|| sum / hits as f64)
}

/// Each motion's label as a small number (equal labels, equal numbers), so
/// a ranking's relevance is an integer comparison.
fn classes(labels: &[Option<String>]) -> Vec<Option<usize>> {
    let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    labels
        .iter()
        .map(|l| {
            let next = seen.len();
            l.as_deref().map(|l| *seen.entry(l).or_insert(next))
        })
        .collect()
}

/// The weighted distances `√(Σ coef · D²)` from every motion that is a
/// query or a library member to every library member, summed once per
/// weighting (the density radii, the diffusion graph and the rankings
/// all read them) in component order, as one pair's sum would be.
struct Table {
    /// The table row of each motion id (`usize::MAX`: none).
    row_of: Vec<usize>,
    width: usize,
    d: Vec<f64>,
}

impl Table {
    /// Sums weighting `w`'s table into `self`, its memory reused.
    fn fill(&mut self, c: &Components, w: &Weights, queries: &[usize], library: &[usize]) {
        let coefs: Vec<(f64, &[f32])> =
            c.comps.iter().map(|k| (w.coef(k), k.sq.as_slice())).filter(|(a, _)| *a > 0.0).collect();
        let mut rows: Vec<usize> = queries.iter().chain(library).copied().collect();
        rows.sort_unstable();
        rows.dedup();
        self.row_of.clear();
        self.row_of.resize(c.n, usize::MAX);
        for (r, &i) in rows.iter().enumerate() {
            self.row_of[i] = r;
        }
        self.width = library.len();
        self.d.clear();
        self.d.resize(rows.len() * self.width, 0.0);
        self.d.par_chunks_mut(self.width.max(1)).zip(&rows).for_each(|(out, &i)| {
            for (a, sq) in &coefs {
                let sq = &sq[i * c.n..(i + 1) * c.n];
                for (o, &j) in out.iter_mut().zip(library) {
                    *o += a * f64::from(sq[j]);
                }
            }
            out.iter_mut().for_each(|o| *o = o.sqrt());
        });
    }

    /// Motion `i`'s distances to the library members, by library position.
    fn row(&self, i: usize) -> &[f64] {
        let r = self.row_of[i];
        &self.d[r * self.width..(r + 1) * self.width]
    }
}

/// The density radii and the diffusion graph of a library's motions by
/// the weighted distance (indextree's, computed on the library alone, by
/// library position), each motion with its nearest, so a left-out query's
/// own distance never counts.
struct Graph {
    density: Option<indextree::density::Density>,
    diffusion: Option<indextree::diffusion::Diffusion>,
    /// Per library position, its nearest other positions.
    near: Vec<Vec<usize>>,
    /// Per library position, the positions whose nearest hold it.
    listed_by: Vec<Vec<usize>>,
    /// Per library position, its divisor when no neighbour is left out.
    divisor: Vec<f64>,
    /// The library position of each motion id (`usize::MAX`: not in it).
    position: Vec<usize>,
}

impl Graph {
    fn new(library: &[usize], table: &Table, ranking: Ranking) -> Graph {
        let k = ranking.density.max(ranking.diffusion);
        let mut position = vec![usize::MAX; library.iter().max().map_or(0, |&m| m + 1)];
        for (p, &j) in library.iter().enumerate() {
            position[j] = p;
        }
        if k == 0 {
            let divisor = vec![1.0; library.len()];
            return Graph {
                density: None,
                diffusion: None,
                near: Vec::new(),
                listed_by: Vec::new(),
                divisor,
                position,
            };
        }
        let lists: Vec<Vec<(usize, f64)>> = (0..library.len())
            .into_par_iter()
            .map(|p| {
                let d = table.row(library[p]);
                let mut row: Vec<(usize, f64)> = (0..library.len()).filter(|&i| i != p).map(|i| (i, d[i])).collect();
                indextree::search::nearest(&mut row, k + 1);
                row
            })
            .collect();
        let near: Vec<Vec<usize>> = lists.iter().map(|l| l.iter().map(|p| p.0).collect()).collect();
        let density = (ranking.density > 0).then(|| indextree::density::Density::from_lists(&lists, ranking.density));
        let diffusion =
            (ranking.diffusion > 0).then(|| indextree::diffusion::Diffusion::from_lists(&lists, ranking.diffusion));
        let density = density.flatten();
        let divisor =
            (0..library.len()).map(|p| density.as_ref().map_or(1.0, |d| d.divisor(p, &near[p], None))).collect();
        let mut listed_by = vec![Vec::new(); library.len()];
        for (p, l) in near.iter().enumerate() {
            l.iter().for_each(|&o| listed_by[o].push(p));
        }
        Graph { density, diffusion: diffusion.flatten(), near, listed_by, divisor, position }
    }

    /// The library position of motion `q`, which its ranking leaves out.
    fn left_out(&self, q: usize) -> Option<usize> {
        self.position.get(q).copied().filter(|&p| p != usize::MAX)
    }

    /// A query's ranking before its head is re-ranked: each library
    /// position with its distance `dist[p]` over its divisor (1 without
    /// density) when position `out` is left out — the stored one unless
    /// `out` is among `p`'s nearest. In position order, `out` left out.
    fn scaled(&self, dist: &[f64], out: Option<usize>) -> Vec<Ranked> {
        let mut row: Vec<Ranked> =
            (0..dist.len()).filter(|&p| Some(p) != out).map(|p| ranked(dist[p] / self.divisor[p], p)).collect();
        if let (Some(d), Some(o)) = (&self.density, out) {
            for &p in &self.listed_by[o] {
                row[p - usize::from(p > o)] = ranked(dist[p] / d.divisor(p, &self.near[p], out), p);
            }
        }
        row
    }

    /// The head of a query's ranking `row` (library positions with their
    /// scaled distances, in any order) as `retrieve` re-ranks it: the
    /// first seeds grown along the graph, only the seeds joined to the
    /// query by their distance `raw`; empty without a graph. Reorders
    /// `row`.
    fn head(&self, row: &mut [Ranked], raw: impl Fn(usize) -> f64, out: Option<usize>) -> Vec<usize> {
        let Some(d) = &self.diffusion else { return Vec::new() };
        let seeds = d.seeds_of(d.shortlist, None).min(row.len());
        if seeds == 0 {
            return Vec::new();
        }
        if seeds < row.len() {
            row.select_nth_unstable(seeds - 1);
        }
        row[..seeds].sort_unstable();
        let seeds: Vec<usize> = row[..seeds].iter().map(|&r| position(r)).collect();
        d.rerank_head(&seeds, |i| raw(seeds[i]), d.shortlist, out)
    }
}

/// The step factors of the search, coarse to fine: each weight is
/// multiplied or divided by one of them (2, √2, ⁴√2).
pub const STEPS: [f64; 3] = [2.0, std::f64::consts::SQRT_2, 1.189_207_115_002_721];
/// The finest of [`STEPS`] alone: a search that starts near an optimum.
pub const FINEST: &[f64] = &[STEPS[STEPS.len() - 1]];
/// Weights stay within this factor of 1 (either way).
const RANGE: f64 = 64.0;
/// A step must gain more than this much mAP to be taken.
const MIN_GAIN: f64 = 1e-4;
/// Rounds over all weights at most, per step size.
const ROUNDS: usize = 8;

/// The result of [`fit`].
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// As searched, within `RANGE` of 1 (a later search may start from
    /// them); [`Weights::normalised`] for reports.
    pub weights: Weights,
    /// mAP of the fitted weights on the training motions.
    pub map: f64,
    pub evaluations: usize,
}

/// Compass search from `start` (Kolda, Lewis and Torczon, SIAM Review
/// 2003): for each of `steps` in turn, each weight is multiplied, then
/// divided, by the step, and the first that raises the leave-one-out mAP
/// of the `train` motions among themselves is kept, until a round over
/// all weights changes nothing; then the next, finer step. Trying both
/// directions of one step before a finer one costs two evaluations a
/// weight where trying all six factors at once cost six, for the same
/// validation mAP (docs/retrieval.md). Only `train × train` entries are
/// read, so motions outside `train` (a validation fold) cannot influence
/// the result. Deterministic.
pub fn fit(
    c: &Components,
    labels: &[Option<String>],
    train: &[usize],
    start: &Weights,
    ranking: Ranking,
    steps: &[f64],
) -> Fit {
    let mut objective = Objective::new(c, labels, train, train, ranking);
    let mut score = |w: &Weights| objective.map(w).unwrap_or(0.0);
    let mut w = start.clone();
    let mut best = score(&w);
    let mut evaluations = 1;
    let params = 5 + w.families.len();
    for &s in steps {
        for _ in 0..ROUNDS {
            let mut improved = false;
            for p in 0..params {
                for f in [s, 1.0 / s] {
                    let v = w.get(p) * f;
                    if !(1.0 / RANGE..=RANGE).contains(&v) {
                        continue;
                    }
                    let cand = w.with(p, v);
                    let m = score(&cand);
                    evaluations += 1;
                    if m > best + MIN_GAIN {
                        (w, best, improved) = (cand, m, true);
                        break;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
    Fit { weights: w, map: best, evaluations }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::rng::SplitMix64;
    use retrieve::eval::average_precision;

    /// Two components: one that separates the labels, one of noise.
    fn toy(n: usize, seed: u64) -> (Components, Vec<Option<String>>) {
        let mut rng = SplitMix64::new(seed);
        let labels: Vec<Option<String>> = (0..n).map(|i| Some(format!("c{}", i % 3))).collect();
        let pos: Vec<f64> = (0..n).map(|i| (i % 3) as f64 + 0.6 * rng.normal()).collect();
        let noise: Vec<f64> = (0..n).map(|_| 3.0 * rng.normal()).collect();
        let sq = |x: &[f64]| (0..n * n).map(|k| (x[k / n] - x[k % n]).powi(2) as f32).collect();
        let comps = vec![
            Component { level: Level::L1, family: "good".into(), sq: sq(&pos) },
            Component { level: Level::L2, family: "good".into(), sq: sq(&noise) },
        ];
        (Components { n, comps }, labels)
    }

    /// The packed key orders as the distance's total order, then the
    /// position: on random pairs, signed zeros, infinities and NaN.
    #[test]
    fn ranked_keys_order_as_distance_then_position() {
        let mut rng = SplitMix64::new(9);
        let mut d: Vec<f64> = (0..200).map(|_| rng.normal() * 10f64.powi((rng.next_u64() % 9) as i32 - 4)).collect();
        d.extend([0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, f64::MIN_POSITIVE, 1.0, 1.0]);
        for (i, &a) in d.iter().enumerate() {
            for (j, &b) in d.iter().enumerate() {
                let want = a.total_cmp(&b).then(i.cmp(&j));
                assert_eq!(ranked(a, i).cmp(&ranked(b, j)), want, "{a} at {i} vs {b} at {j}");
            }
        }
        assert_eq!(position(ranked(2.5, 1234)), 1234);
    }

    #[test]
    fn map_is_one_when_the_classes_are_apart() {
        let n = 6;
        let labels: Vec<Option<String>> = (0..n).map(|i| Some(format!("c{}", i / 3))).collect();
        let x: Vec<f64> = (0..n).map(|i| (i / 3) as f64 * 10.0 + i as f64 * 0.1).collect();
        let sq = (0..n * n).map(|k| (x[k / n] - x[k % n]).powi(2) as f32).collect();
        let c = Components { n, comps: vec![Component { level: Level::L1, family: "f".into(), sq }] };
        let all: Vec<usize> = (0..n).collect();
        assert_eq!(map_of(&c, &Weights::equal(&["f".into()]), &labels, &all, &all, Ranking::PLAIN), Some(1.0));
        // Average precision by hand: hits at ranks 1 and 3 of 2 relevant.
        assert!((average_precision(&[true, false, true], 2) - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn fitting_turns_the_noise_down_and_gains() {
        let (c, labels) = toy(60, 1);
        let train: Vec<usize> = (0..60).collect();
        let start = Weights::equal(&["good".into()]);
        let before = map_of(&c, &start, &labels, &train, &train, Ranking::PLAIN).unwrap();
        let f = fit(&c, &labels, &train, &start, Ranking::PLAIN, &STEPS);
        assert!(f.map > before + 0.05, "{before} -> {}", f.map);
        assert!(f.weights.levels[1] < 0.1 * f.weights.levels[0], "{:?}", f.weights);
        assert_eq!(fit(&c, &labels, &train, &start, Ranking::PLAIN, &STEPS), f, "deterministic");
    }

    #[test]
    fn nothing_outside_train_is_read() {
        let (c, labels) = toy(60, 2);
        let train: Vec<usize> = (0..40).collect();
        let start = Weights::equal(&["good".into()]);
        let f = fit(&c, &labels, &train, &start, Ranking::PLAIN, &STEPS);
        // Garbage in every entry that touches a non-training motion, and
        // other labels for those motions: the same fit.
        let mut g = c.clone();
        for comp in &mut g.comps {
            for (k, v) in comp.sq.iter_mut().enumerate() {
                if k / 60 >= 40 || k % 60 >= 40 {
                    *v = f32::NAN;
                }
            }
        }
        let mut other = labels.clone();
        other[40..].iter_mut().for_each(|l| *l = Some("c0".into()));
        assert_eq!(fit(&g, &other, &train, &start, Ranking::PLAIN, &STEPS), f);
        // The density radii and the diffusion graph are measured among the
        // training motions alone.
        let d = Ranking::DEFAULT;
        assert_eq!(fit(&g, &other, &train, &start, d, &STEPS), fit(&c, &labels, &train, &start, d, &STEPS));
    }

    /// With diffusion, the head is re-ranked as `retrieve` re-ranks it:
    /// recomputed here with `indextree::diffusion` on lists built by
    /// sorting, by motion id in a library that is not every motion (so a
    /// position taken for an id would show), queries in and out of it.
    #[test]
    fn diffusion_re_ranks_the_head_as_retrieve_does() {
        let n = 40;
        let (c, labels) = toy(n, 4);
        let w = Weights::equal(&["good".into()]);
        let library: Vec<usize> = (0..n).filter(|i| i % 4 != 1).collect();
        let queries: Vec<usize> = (0..n).collect();
        let d = |i: usize, j: usize| (f64::from(c.comps[0].sq[i * n + j]) + f64::from(c.comps[1].sq[i * n + j])).sqrt();
        let (k, kd) = (3, 4);
        let lists: Vec<Vec<(usize, f64)>> = library
            .iter()
            .map(|&j| {
                let mut r: Vec<(usize, f64)> =
                    (0..library.len()).filter(|&p| library[p] != j).map(|p| (p, d(j, library[p]))).collect();
                r.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                r.truncate(kd.max(k) + 1);
                r
            })
            .collect();
        let g = indextree::diffusion::Diffusion::from_lists(&lists, k).unwrap();
        let dens = indextree::density::Density::from_lists(&lists, kd).unwrap();
        let aps: Vec<f64> = queries
            .iter()
            .map(|&q| {
                let out = library.iter().position(|&j| j == q);
                let near = |p: usize| lists[p].iter().map(|e| e.0).collect::<Vec<_>>();
                let mut row: Vec<(f64, usize)> = (0..library.len())
                    .filter(|&p| Some(p) != out)
                    .map(|p| (d(q, library[p]) / dens.divisor(p, &near(p), out), p))
                    .collect();
                row.sort_by(|a, b| a.0.total_cmp(&b.0).then(library[a.1].cmp(&library[b.1])));
                let seeds: Vec<usize> = row.iter().take(g.seeds).map(|r| r.1).collect();
                let head = g.head(&seeds, g.shortlist, out);
                let measured: Vec<(usize, f64)> = head
                    .iter()
                    .map(|&p| (p, if seeds.contains(&p) { d(q, library[p]) } else { f64::INFINITY }))
                    .collect();
                let mut order: Vec<usize> = g.rerank(&measured, out).into_iter().map(|i| head[i]).collect();
                order.extend(row.iter().map(|r| r.1).filter(|p| !head.contains(p)));
                let rel: Vec<bool> = order.iter().map(|&p| labels[library[p]] == labels[q]).collect();
                average_precision(&rel, rel.iter().filter(|&&r| r).count())
            })
            .collect();
        let want = aps.iter().sum::<f64>() / aps.len() as f64;
        let got = map_of(&c, &w, &labels, &queries, &library, Ranking { density: kd, diffusion: k }).unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        assert_ne!(got, map_of(&c, &w, &labels, &queries, &library, Ranking { density: kd, diffusion: 0 }).unwrap());
    }

    /// With density, each library motion's distance is divided by its
    /// distance to its k-th nearest other library motion, the query left
    /// out, to the power ¼: recomputed here by sorting.
    #[test]
    fn density_scaling_matches_a_by_hand_ranking() {
        let (c, labels) = toy(30, 3);
        let w = Weights::equal(&["good".into()]);
        let (queries, library): (Vec<usize>, Vec<usize>) = ((0..30).step_by(3).collect(), (0..30).collect());
        let d =
            |i: usize, j: usize| (f64::from(c.comps[0].sq[i * 30 + j]) + f64::from(c.comps[1].sq[i * 30 + j])).sqrt();
        let k = 4;
        let aps: Vec<f64> = queries
            .iter()
            .map(|&q| {
                let div = |j: usize| {
                    let mut r: Vec<f64> = library.iter().filter(|&&i| i != j && i != q).map(|&i| d(j, i)).collect();
                    r.sort_by(f64::total_cmp);
                    r[k - 1].powf(0.25)
                };
                let mut row: Vec<(f64, usize)> =
                    library.iter().filter(|&&j| j != q).map(|&j| (d(q, j) / div(j), j)).collect();
                row.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let rel: Vec<bool> = row.iter().map(|&(_, j)| labels[j] == labels[q]).collect();
                average_precision(&rel, rel.iter().filter(|&&r| r).count())
            })
            .collect();
        let want = aps.iter().sum::<f64>() / aps.len() as f64;
        let ranking = Ranking { density: k, diffusion: 0 };
        let got = map_of(&c, &w, &labels, &queries, &library, ranking).unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        assert_ne!(got, map_of(&c, &w, &labels, &queries, &library, Ranking::PLAIN).unwrap());
    }
}
