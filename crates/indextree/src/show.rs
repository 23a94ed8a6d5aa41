//! `indextree show`: a text summary and a Graphviz picture of a tree.

use crate::IndexTree;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Label purity of a set of motions: the share of its labelled members that
/// carry its most common label (`None` when no member is labelled), with that
/// label (ties: the label that sorts first).
pub fn purity(tree: &IndexTree, members: &[usize]) -> Option<(f64, String, usize)> {
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for &m in members {
        if let Some(l) = &tree.labels[m] {
            *count.entry(l.as_str()).or_default() += 1;
        }
    }
    let labelled: usize = count.values().sum();
    let (label, top) = count.iter().fold(None::<(&str, usize)>, |best, (&l, &c)| match best {
        Some((_, bc)) if bc >= c => best,
        _ => Some((l, c)),
    })?;
    Some((top as f64 / labelled as f64, label.to_string(), top))
}

/// Overall leaf purity: Σ over leaves of the majority label's count divided
/// by the number of labelled motions (`None` without labels).
pub fn leaf_purity(tree: &IndexTree) -> Option<f64> {
    let mut top = 0usize;
    let mut labelled = 0usize;
    for leaf in tree.leaves() {
        let members = &tree.nodes[leaf].members;
        if let Some((_, _, t)) = purity(tree, members) {
            top += t;
            labelled += members.iter().filter(|&&m| tree.labels[m].is_some()).count();
        }
    }
    (labelled > 0).then(|| top as f64 / labelled as f64)
}

/// The text `indextree show` prints.
pub fn summary(tree: &IndexTree) -> String {
    let mut s = String::new();
    overview(&mut s, tree);
    let _ = writeln!(s, "nodes (depth-first):");
    // Depth-first so that the indentation reads as the tree.
    let mut order = Vec::with_capacity(tree.nodes.len());
    let mut stack = vec![0usize];
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(tree.nodes[i].children.iter().rev());
    }
    for i in order {
        node_line(&mut s, tree, i);
    }
    s
}

/// The summary's head: counts, build settings, leaf sizes, samples and
/// leaf purity.
fn overview(s: &mut String, tree: &IndexTree) {
    let leaves = tree.leaves();
    let depth = tree.nodes.iter().map(|n| n.depth).max().unwrap_or(0);
    let st = &tree.settings.build;
    let _ = writeln!(s, "motions: {}", tree.ids.len());
    let _ = writeln!(
        s,
        "nodes: {}  inner: {}  leaves: {}  depth: {depth}",
        tree.nodes.len(),
        tree.nodes.len() - leaves.len(),
        leaves.len()
    );
    let _ = writeln!(
        s,
        "settings: s={} k={} min_leaf={} merge_rule={} alpha_max={} min_child={}",
        st.s, st.k, st.min_leaf, st.nn.merge_rule, st.nn.alpha_max, st.min_child
    );
    let mut sizes: Vec<usize> = leaves.iter().map(|&l| tree.nodes[l].members.len()).collect();
    sizes.sort_unstable();
    let _ = writeln!(
        s,
        "leaf sizes: min {} median {} max {}  [{}]",
        sizes.first().unwrap_or(&0),
        sizes.get(sizes.len() / 2).unwrap_or(&0),
        sizes.last().unwrap_or(&0),
        sizes.iter().map(usize::to_string).collect::<Vec<_>>().join(" ")
    );
    let samples: usize = tree.nodes.iter().map(|n| n.samples.len()).sum();
    let _ = writeln!(s, "samples: {samples} in {} inner nodes", tree.nodes.len() - leaves.len());
    match leaf_purity(tree) {
        Some(p) => {
            let _ = writeln!(s, "leaf purity: {p:.3}");
        }
        None => {
            let _ = writeln!(s, "leaf purity: n/a (no labels)");
        }
    }
}

/// Node `i`'s line, indented by its depth.
fn node_line(s: &mut String, tree: &IndexTree, i: usize) {
    let n = &tree.nodes[i];
    let indent = "  ".repeat(n.depth + 1);
    match n.level {
        Some(l) => {
            let _ = writeln!(
                s,
                "{indent}{} #{i} split on {l}: {} members, {} children, {} samples",
                n.path,
                n.members.len(),
                n.children.len(),
                n.samples.len()
            );
        }
        None => {
            let pur = purity(tree, &n.members).map(|(p, l, _)| format!(", purity {p:.3} ({l})")).unwrap_or_default();
            let _ = writeln!(s, "{indent}{} #{i} leaf: {} members{pur}", n.path, n.members.len());
        }
    }
}

/// Graphviz: one box per node (path, level or size and purity), edges to
/// children.
pub fn dot(tree: &IndexTree) -> String {
    let mut s = String::from("digraph indextree {\n  node [shape=box, fontname=\"Helvetica\"];\n");
    for (i, n) in tree.nodes.iter().enumerate() {
        let label = match n.level {
            Some(l) => format!("{}\\n{} motions\\nsplit on {l}, {} samples", n.path, n.members.len(), n.samples.len()),
            None => {
                let pur = purity(tree, &n.members).map(|(p, l, _)| format!("\\n{l} {p:.2}")).unwrap_or_default();
                format!("{}\\n{} motions{pur}", n.path, n.members.len())
            }
        };
        let label = label.replace('"', "\\\"");
        let _ = writeln!(s, "  n{i} [label=\"{label}\"];");
        for &c in &n.children {
            let _ = writeln!(s, "  n{i} -> n{c};");
        }
    }
    s.push_str("}\n");
    s
}
