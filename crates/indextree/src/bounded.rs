//! The bounded-fan-out tree, the default build (the paper's flat tree is
//! [`crate::build`], `--paper`).
//!
//! A node is partitioned by the NN rule of §4.1 exactly as in the paper
//! (on the distances of the node's level, restricted to its members, with
//! pass-through when a level yields one cluster). What differs is what a
//! node does with more clusters than the fan-out bound B
//! ([`crate::BuildOptions::fanout`]): the clusters are grouped under
//! intermediate nodes by clustering their medoids on the same level's
//! distances (the NN rule again, on the medoids, repeated until at most B
//! groups are left), and each intermediate node groups its own clusters the
//! same way, recursively. So no node has more than B children, a query is
//! compared with at most B·s samples per node, and the depth grows like
//! log_B of the number of clusters.
//!
//! An intermediate node's representative (its sample at its parent) is the
//! medoid of its clusters' medoids (least summed distance among them, ties
//! to the smaller motion index), then the nearest other cluster medoids up
//! to `s` samples; a cluster's samples are, as in the paper build, its `s`
//! members nearest its medoid.

use crate::dist::Distances;
use crate::{BuildOptions, Node, Sample};
use motion_model::LevelSel;
use nncluster::nn_cluster;
use std::collections::VecDeque;

/// A cluster about to become a child: members (library indices, sorted)
/// and its samples (medoid first).
#[derive(Clone, Debug)]
pub(crate) struct Part {
    pub members: Vec<usize>,
    pub samples: Vec<usize>,
}

enum Task {
    /// Partition the node with the NN rule, trying levels from `li` on.
    Split { id: usize, li: usize },
    /// Make `parts` (clusters on `level`) the node's children, grouped
    /// under intermediate nodes when there are more than the fan-out.
    Attach { id: usize, level: LevelSel, next: usize, parts: Vec<Part> },
}

/// Builds the nodes of a bounded tree over `root` (library indices,
/// sorted) with distances `d`. Node 0 is the root; breadth-first.
pub(crate) fn bounded_nodes(d: &dyn Distances, root: Vec<usize>, opts: &BuildOptions) -> Vec<Node> {
    let mut b = Builder { d, opts, nodes: vec![node(0, root, "0".into(), false)], queue: VecDeque::new() };
    b.queue.push_back(Task::Split { id: 0, li: 0 });
    b.run();
    b.nodes
}

/// Splits the (leaf) node `id` of an existing tree further, as the
/// bounded build would, appending the new nodes. Used by the sampled build
/// once the rest of the library has been assigned to the leaves.
pub(crate) fn split_leaf(d: &dyn Distances, nodes: &mut Vec<Node>, id: usize, li: usize, opts: &BuildOptions) {
    let mut b = Builder { d, opts, nodes: std::mem::take(nodes), queue: VecDeque::new() };
    b.queue.push_back(Task::Split { id, li });
    b.run();
    *nodes = b.nodes;
}

fn node(depth: usize, members: Vec<usize>, path: String, group: bool) -> Node {
    Node { depth, level: None, members, children: vec![], samples: vec![], path, group }
}

struct Builder<'a> {
    d: &'a dyn Distances,
    opts: &'a BuildOptions,
    nodes: Vec<Node>,
    queue: VecDeque<Task>,
}

impl Builder<'_> {
    fn run(&mut self) {
        while let Some(task) = self.queue.pop_front() {
            match task {
                Task::Split { id, li } => self.split(id, li),
                Task::Attach { id, level, next, parts } => self.attach(id, level, next, parts),
            }
        }
    }

    /// The level index after `li` for the children of a node split there:
    /// the next level, or the same one again when it is the last and the
    /// options repeat it.
    fn next_level(&self, li: usize) -> usize {
        let n = self.opts.levels.len();
        if li + 1 < n {
            li + 1
        } else if self.opts.repeat_last {
            li
        } else {
            n
        }
    }

    fn split(&mut self, id: usize, first: usize) {
        let members = self.nodes[id].members.clone();
        if members.len() < self.opts.min_leaf.max(2) {
            return;
        }
        let mut li = first;
        while li < self.opts.levels.len() {
            let level = self.opts.levels[li];
            let sub = self.d.submatrix(level, &members);
            let k = members.len();
            let mut clusters = nn_cluster(k, &sub, &self.opts.nn).clusters;
            if self.opts.min_child > 0 {
                clusters = crate::absorb_small(k, &sub, clusters, self.opts.min_child);
            }
            if clusters.len() >= 2 {
                let parts = clusters
                    .iter()
                    .map(|cl| Part {
                        members: cl.iter().map(|&i| members[i]).collect(),
                        samples: centre_samples_in(&sub, k, cl, self.opts.s).into_iter().map(|i| members[i]).collect(),
                    })
                    .collect();
                let next = self.next_level(li);
                self.queue.push_back(Task::Attach { id, level, next, parts });
                return;
            }
            // Pass-through: a level that does not split tries the next one;
            // a repeated level would only give the same single cluster.
            li += 1;
        }
    }

    fn attach(&mut self, id: usize, level: LevelSel, next: usize, parts: Vec<Part>) {
        self.nodes[id].level = Some(level);
        let groups = if parts.len() <= self.opts.fanout.max(2) || self.opts.fanout == 0 {
            parts.into_iter().map(|p| vec![p]).collect()
        } else {
            group_parts(self.d, level, parts, self.opts)
        };
        for (pos, g) in groups.into_iter().enumerate() {
            let child = self.nodes.len();
            let path = format!("{}.{pos}", self.nodes[id].path);
            let depth = self.nodes[id].depth + 1;
            let samples = if g.len() == 1 {
                let part = g.into_iter().next().expect("one part");
                self.nodes.push(node(depth, part.members, path, false));
                self.queue.push_back(Task::Split { id: child, li: next });
                part.samples
            } else {
                let mut members: Vec<usize> = g.iter().flat_map(|p| p.members.iter().copied()).collect();
                members.sort_unstable();
                let samples = group_samples(self.d, level, &g, self.opts.s);
                self.nodes.push(node(depth, members, path, true));
                self.queue.push_back(Task::Attach { id: child, level, next, parts: g });
                samples
            };
            self.nodes[id].samples.extend(samples.into_iter().map(|motion| Sample { motion, child }));
            self.nodes[id].children.push(child);
        }
    }
}

/// The medoid of the cluster `cl` (local indices into the `k × k`
/// submatrix `sub`) and the `s` members nearest it, medoid first; ties to
/// the smaller index, as [`crate::centre_samples`].
pub(crate) fn centre_samples_in(sub: &[f64], k: usize, cl: &[usize], s: usize) -> Vec<usize> {
    let medoid = medoid_in(sub, k, cl);
    let mut rest: Vec<usize> = cl.iter().copied().filter(|&j| j != medoid).collect();
    rest.sort_by(|&a, &b| sub[medoid * k + a].total_cmp(&sub[medoid * k + b]).then(a.cmp(&b)));
    std::iter::once(medoid).chain(rest).take(s).collect()
}

/// The member of `cl` with the least summed distance to the others.
pub(crate) fn medoid_in(sub: &[f64], k: usize, cl: &[usize]) -> usize {
    let cost = |i: usize| -> f64 { cl.iter().filter(|&&j| j != i).map(|&j| sub[i * k + j]).sum() };
    let mut best = cl[0];
    let mut best_cost = cost(best);
    for &i in &cl[1..] {
        let c = cost(i);
        if c.total_cmp(&best_cost).is_lt() {
            best = i;
            best_cost = c;
        }
    }
    best
}

/// Samples of an intermediate node holding `parts`: the medoid of the
/// parts' medoids, then the nearest other part medoids, `s` in all.
fn group_samples(d: &dyn Distances, level: LevelSel, parts: &[Part], s: usize) -> Vec<usize> {
    let meds: Vec<usize> = parts.iter().map(|p| p.samples[0]).collect();
    let k = meds.len();
    let sub = d.submatrix(level, &meds);
    let all: Vec<usize> = (0..k).collect();
    centre_samples_in(&sub, k, &all, s).into_iter().map(|i| meds[i]).collect()
}

/// Partitions more than B parts into 2…B groups: the NN rule on the parts'
/// medoids merges them into groups, then on the groups' medoids, and so on
/// while more than B groups are left; if the rule stops making progress
/// (one cluster, or none merged), the groups left are assigned to their
/// nearest of B seeds picked farthest-first. Groups are ordered by their
/// smallest member, parts inside a group likewise.
pub(crate) fn group_parts(d: &dyn Distances, level: LevelSel, parts: Vec<Part>, opts: &BuildOptions) -> Vec<Vec<Part>> {
    let b = opts.fanout.max(2);
    let meds: Vec<usize> = parts.iter().map(|p| p.samples[0]).collect();
    let p = meds.len();
    let dm = d.submatrix(level, &meds);
    // groups of part indices (local to `parts`)
    let mut groups: Vec<Vec<usize>> = (0..p).map(|i| vec![i]).collect();
    while groups.len() > b {
        let reps: Vec<usize> = groups.iter().map(|g| medoid_in(&dm, p, g)).collect();
        let g = reps.len();
        let dm = &dm;
        let sub: Vec<f64> = reps.iter().flat_map(|&a| reps.iter().map(move |&c| dm[a * p + c])).collect();
        let cl = nn_cluster(g, &sub, &opts.nn).clusters;
        if cl.len() < 2 || cl.len() == g {
            break;
        }
        groups = cl.iter().map(|c| merged(c.iter().map(|&i| &groups[i]))).collect();
    }
    if groups.len() > b {
        groups = nearest_of_seeds(&dm, p, groups, b);
    }
    let mut out: Vec<Vec<Part>> = Vec::with_capacity(groups.len());
    let mut parts: Vec<Option<Part>> = parts.into_iter().map(Some).collect();
    for g in groups {
        out.push(g.into_iter().map(|i| parts[i].take().expect("each part in one group")).collect());
    }
    for g in &mut out {
        g.sort_by_key(|p| p.members[0]);
    }
    out.sort_by_key(|g| g[0].members[0]);
    out
}

fn merged<'a>(gs: impl Iterator<Item = &'a Vec<usize>>) -> Vec<usize> {
    let mut v: Vec<usize> = gs.flat_map(|g| g.iter().copied()).collect();
    v.sort_unstable();
    v
}

/// Groups (of parts, local indices into the `p × p` medoid matrix `dm`)
/// assigned to the nearest of `b` seeds: the group medoids picked
/// farthest-first from the first group's (each next seed the one whose
/// nearest seed is farthest; ties to the earlier group). Every seed keeps
/// its own group, so there are exactly `b` groups.
fn nearest_of_seeds(dm: &[f64], p: usize, groups: Vec<Vec<usize>>, b: usize) -> Vec<Vec<usize>> {
    let reps: Vec<usize> = groups.iter().map(|g| medoid_in(dm, p, g)).collect();
    let mut seeds = vec![0usize];
    let mut near: Vec<f64> = reps.iter().map(|&r| dm[reps[0] * p + r]).collect();
    while seeds.len() < b {
        let far = (0..reps.len())
            .filter(|i| !seeds.contains(i))
            .max_by(|&x, &y| near[x].total_cmp(&near[y]).then(y.cmp(&x)))
            .expect("more groups than seeds");
        seeds.push(far);
        for (i, &r) in reps.iter().enumerate() {
            near[i] = near[i].min(dm[reps[far] * p + r]);
        }
    }
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); b];
    for (gi, g) in groups.into_iter().enumerate() {
        let to = match seeds.iter().position(|&s| s == gi) {
            Some(si) => si,
            None => (0..b)
                .min_by(|&x, &y| {
                    dm[reps[seeds[x]] * p + reps[gi]].total_cmp(&dm[reps[seeds[y]] * p + reps[gi]]).then(x.cmp(&y))
                })
                .expect("b ≥ 1"),
        };
        out[to].extend(g);
    }
    for g in &mut out {
        g.sort_unstable();
    }
    out
}
