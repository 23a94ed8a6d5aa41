//! The retrieval library on hand-made motions run through the real stages
//! (key-frames, elastic matrices, index tree), checked against brute force
//! and the body matrix.

mod common;

use motion_model::ExitCode;
use retrieve::eval::{self, Searcher};
use retrieve::{Library, QueryOptions};

fn library(dir: &std::path::Path, classes: u64, per_class: usize) -> (Library, common::Built) {
    let built = common::build(dir, common::synth_library(classes, per_class, 7), &common::small_tree());
    let lib = Library::load(&built.index).expect("library loads");
    (lib, built)
}

#[test]
fn brute_force_ranking_is_the_sorted_body_matrix_row() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, built) = library(dir.path(), 3, 5);
    let n = lib.len();
    for q in 0..n {
        let opts = QueryOptions { top: n, brute: true, ..Default::default() };
        let res = lib.query_id(q, &opts).unwrap();
        let want = eval::matrix_ranking(&built.body, q);
        let got: Vec<usize> = res.hits.iter().map(|h| h.index).collect();
        assert_eq!(got, want, "query {q}");
        for h in &res.hits {
            assert_eq!(h.distance, built.body.get(q, h.index), "query {q} hit {}", h.id);
            assert_eq!(h.leaf_path, lib.leaf_of(h.index));
        }
        // Early abandoning with a top-3 bound changes nothing but the length.
        let top3 = lib.query_id(q, &QueryOptions { top: 3, brute: true, ..Default::default() }).unwrap();
        assert_eq!(top3.hits, res.hits[..3].to_vec());
    }
}

/// A library is prepared a chunk of motions at a time (256 a thread) and
/// keeps each motion's description without its features: over several
/// chunks (one thread, 300 motions) every member is still in the index's
/// order with the distances of the body matrix.
#[test]
fn a_library_of_several_chunks_ranks_as_its_body_matrix() {
    let dir = tempfile::tempdir().unwrap();
    let built = common::build(dir.path(), common::synth_library(3, 100, 11), &common::small_tree());
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let lib = one.install(|| Library::load(&built.index)).expect("library loads");
    assert_eq!(lib.ids(), built.motions.iter().map(|m| m.id.clone()).collect::<Vec<_>>());
    for (i, m) in built.motions.iter().enumerate() {
        let kept = lib.motion(i).unwrap();
        assert!(kept.features.is_empty() && kept.frames == m.frames && kept.label == m.label, "{}", m.id);
    }
    for q in [0, 150, 299] {
        let res = lib.query_id(q, &QueryOptions { top: lib.len(), brute: true, ..Default::default() }).unwrap();
        assert_eq!(res.hits.iter().map(|h| h.index).collect::<Vec<_>>(), eval::matrix_ranking(&built.body, q));
        for h in &res.hits {
            assert_eq!(h.distance, built.body.get(q, h.index), "query {q} hit {}", h.id);
        }
    }
}

#[test]
fn tree_with_a_beam_over_every_leaf_is_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, _) = library(dir.path(), 3, 6);
    let leaves = lib.tree.leaves().len();
    assert!(leaves >= 3, "the test needs a tree with several leaves, got {leaves}");
    for q in 0..lib.len() {
        let wide = QueryOptions { top: 6, beam: lib.tree.nodes.len(), ..Default::default() };
        let tree = lib.query_id(q, &wide).unwrap();
        assert_eq!(tree.reached.len(), leaves);
        let brute = lib.query_id(q, &QueryOptions { top: 6, brute: true, ..Default::default() }).unwrap();
        assert_eq!(tree.hits, brute.hits, "query {q}");
    }
}

/// A candidate pool as large as the library ranks every motion, whatever
/// leaf the descent reached: the tree's hits are brute force's.
#[test]
fn pool_of_the_whole_library_is_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, _) = library(dir.path(), 3, 6);
    let n = lib.len();
    for q in 0..n {
        let tree = lib.query_id(q, &QueryOptions { top: 5, pool: n, ..Default::default() }).unwrap();
        let brute = lib.query_id(q, &QueryOptions { top: 5, brute: true, ..Default::default() }).unwrap();
        assert_eq!(tree.hits, brute.hits, "query {q}");
        assert_eq!(tree.candidates, n - 1);
    }
}

#[test]
fn top_up_always_gives_k_results_and_never_the_query() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, _) = library(dir.path(), 3, 6);
    let n = lib.len();
    let smallest = lib.tree.leaves().iter().map(|&l| lib.tree.nodes[l].members.len()).min().unwrap();
    for q in 0..n {
        for top in [1, 3, smallest, smallest + 1, n - 1, n + 5] {
            let res = lib.query_id(q, &QueryOptions { top, ..Default::default() }).unwrap();
            assert_eq!(res.hits.len(), top.min(n - 1), "query {q} top {top}");
            assert!(res.hits.iter().all(|h| h.index != q));
            assert!(res.hits.windows(2).all(|w| (w[0].distance, &w[0].id) <= (w[1].distance, &w[1].id)));
            assert_eq!(res.hits.iter().map(|h| h.rank).collect::<Vec<_>>(), (1..=res.hits.len()).collect::<Vec<_>>());
            assert!(res.descent_evals > 0 && res.evals == res.descent_evals + res.candidates);
            // Paging on lists the whole library once, starting with the answer.
            let all = lib.query_id(q, &QueryOptions { top, rank_all: true, ..Default::default() }).unwrap();
            assert_eq!(all.hits[..res.hits.len()], res.hits[..]);
            let mut listed: Vec<usize> = all.hits.iter().map(|h| h.index).collect();
            listed.sort();
            assert_eq!(listed, (0..n).filter(|&m| m != q).collect::<Vec<_>>());
        }
    }
}

/// A library where one motion has an exact copy: leave-one-out must return
/// the copy (distance 0) first and never the query itself; if the query were
/// not left out it would come first (distance 0, and its id sorts first).
#[test]
fn leave_one_out_leaves_the_query_out() {
    let dir = tempfile::tempdir().unwrap();
    let mut motions = common::synth_library(3, 4, 3);
    let mut copy = motions[0].clone();
    copy.id = "c0_00_copy.bvh".into();
    motions.push(copy);
    let built = common::build(dir.path(), motions, &common::small_tree());
    let lib = Library::load(&built.index).unwrap();
    let copy = lib.position("c0_00_copy.bvh").unwrap();
    let orig = lib.position("c0_00.bvh").unwrap();
    // Brute force, and the tree with a beam over every leaf (the plain
    // descent may classify the query away from its copy, which is not one
    // of the samples).
    let wide = lib.tree.nodes.len();
    for (brute, beam) in [(true, 1), (false, wide)] {
        let opts = QueryOptions { top: 5, brute, beam, ..Default::default() };
        let res = lib.query_id(orig, &opts).unwrap();
        assert_eq!(res.hits[0].index, copy, "brute {brute}: {:?}", res.hits);
        assert_eq!(res.hits[0].distance, 0.0);
        assert!(res.hits.iter().all(|h| h.index != orig));
        // Without leave-one-out the query finds itself first.
        let cheat = lib.query(lib.seqs(orig).unwrap(), &opts).unwrap();
        assert_eq!(cheat.hits[0].index, orig);
    }
    for q in 0..lib.len() {
        assert!(lib.query_id(q, &QueryOptions::default()).unwrap().hits.iter().all(|h| h.index != q));
    }
    // The evaluation uses the same exclusion: brute force's leave-one-out
    // equals the evaluation of the body matrix row by row without the
    // diagonal.
    let loo = eval::leave_one_out(&lib, &QueryOptions { top: 10, ..Default::default() }, false);
    let from_matrix = eval::evaluate_matrix(&built.body, lib.labels());
    assert_eq!(loo.brute.map, from_matrix.map);
    assert_eq!(loo.brute.nn1_accuracy, from_matrix.nn1_accuracy);
    assert_eq!(loo.brute.pr11, from_matrix.pr11);
    assert_eq!(loo.brute.queries, lib.len());
}

#[test]
fn evaluation_is_the_same_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, _) = library(dir.path(), 3, 5);
    let opts = QueryOptions { top: 5, ..Default::default() };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut r = pool.install(|| eval::leave_one_out(&lib, &opts, false));
        r.tree.ms_per_query = 0.0;
        r.brute.ms_per_query = 0.0;
        r.tree.ms_per_query_median = 0.0;
        r.brute.ms_per_query_median = 0.0;
        r
    };
    let one = run(1);
    assert_eq!(one, run(2));
    eprintln!(
        "synthetic: tree mAP {:.3}, brute mAP {:.3}, overlap {:.3}",
        one.tree.map, one.brute.map, one.top10_overlap
    );
    // Chance is about 0.3 for three classes of five; the floor is 0.05
    // under the measured figure.
    assert!(one.brute.map >= 0.91, "brute mAP {}, measured 0.967", one.brute.map);
}

#[test]
fn query_by_motion_is_key_framed_as_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, built) = library(dir.path(), 3, 4);
    // A library motion presented as an outside query gets the library's
    // key-frames and so the library's sequences: distance 0 to itself.
    let m = &built.motions[2];
    let (kf, seqs) = lib.prepare_query(m, "q").unwrap();
    assert_eq!(kf.keyframes, built.keyframes[2].keyframes);
    let res = lib.query(&seqs, &QueryOptions { top: 3, ..Default::default() }).unwrap();
    assert_eq!(res.hits[0].id, m.id);
    assert_eq!(res.hits[0].distance, 0.0);
    // Other dimensions are refused with the source named.
    let mut bad = m.clone();
    for row in bad.features.get_mut(&motion_model::Level::L3).unwrap() {
        row.push(0.0);
    }
    let err = lib.prepare_query(&bad, "q.jsonl:1").unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("q.jsonl:1") && err.to_string().contains("L3"), "{err}");
    assert_eq!(Searcher::ids(&lib).len(), lib.len());
}

/// The default index (bounded tree, neighbour lists, density radii) and
/// the default query (pool, ef) on a generated library of 200 clips, where
/// brute force is the density-scaled body matrix with its head (the first
/// 10 grown along the graph, or with `--seeds 0` the first 40) re-ranked by
/// diffusion (recomputed from the matrix alone): brute force equals that
/// ranking exactly, and the tree's top 10 equal brute force's on at least
/// 95% of the leave-one-out queries (the index issue's test), at far fewer
/// distance evaluations. Measured 0.970 (0.950 with a head of the first 40,
/// 0.955 before the density scaling, 0.940 at the former pool of 30, its
/// misses queries routed into another class's subtree:
/// `retrieve::DEFAULT_POOL`).
#[test]
fn default_tree_finds_brute_forces_top_10() {
    let dir = tempfile::tempdir().unwrap();
    let (built, _) = common::build_bvh_with(dir.path(), 25, &indextree::BuildOptions::default());
    let lib = Library::load(&built.index).unwrap();
    let n = lib.len();
    assert!(lib.tree.settings.brute_force.is_none() && !lib.tree.settings.build.paper);
    let density = lib.tree.density.clone().expect("the default index has density radii");
    assert_eq!((density.k, density.exponent), (indextree::density::DEFAULT_DENSITY_K, 0.25));
    let diffusion = lib.tree.diffusion.clone().expect("the default index has a diffusion graph");
    assert_eq!(diffusion.k, indextree::diffusion::DEFAULT_DIFFUSION_K);
    let opts = QueryOptions { top: 10, pool: retrieve::DEFAULT_POOL, ef: retrieve::DEFAULT_EF, ..Default::default() };
    let (mut equal, mut evals) = (0, 0);
    for q in 0..n {
        let want = common::diffused_ranking(&built.body, q, (density.k, density.exponent), &diffusion);
        let brute = lib.query_id(q, &QueryOptions { brute: true, rank_all: true, ..opts.clone() }).unwrap();
        assert_eq!(brute.hits.iter().map(|h| h.index).collect::<Vec<_>>(), want, "brute force, query {q}");
        // --shortlist 0: the density-scaled ranking alone, by distance.
        let plain =
            lib.query_id(q, &QueryOptions { brute: true, rank_all: true, shortlist: Some(0), ..opts.clone() }).unwrap();
        let scaled = common::scaled_ranking(&built.body, q, density.k, density.exponent);
        assert_eq!(plain.hits.iter().map(|h| h.index).collect::<Vec<_>>(), scaled, "--shortlist 0, query {q}");
        // --seeds 0: the head is the answer's first 40 (a format-4 index's).
        let nearest =
            lib.query_id(q, &QueryOptions { brute: true, rank_all: true, seeds: Some(0), ..opts.clone() }).unwrap();
        let four = indextree::diffusion::Diffusion { seeds: 0, ..diffusion.clone() };
        let want_four = common::diffused_ranking(&built.body, q, (density.k, density.exponent), &four);
        assert_eq!(nearest.hits.iter().map(|h| h.index).collect::<Vec<_>>(), want_four, "--seeds 0, query {q}");
        assert!(plain.hits.windows(2).all(|w| w[0].distance <= w[1].distance));
        let want: Vec<usize> = want.into_iter().take(10).collect();
        let tree = lib.query_id(q, &opts).unwrap();
        let got: Vec<usize> = tree.hits.iter().map(|h| h.index).collect();
        equal += (got == want) as usize;
        evals += tree.evals;
    }
    let share = equal as f64 / n as f64;
    let per = evals as f64 / n as f64;
    eprintln!("top 10 equal to brute force on {share:.3} of {n} queries, {per:.1} evaluations per query");
    assert!(share >= 0.95, "top 10 equal to brute force on {share:.3} of the queries");
    assert!(per < 0.7 * (n - 1) as f64, "{per:.1} evaluations per query, brute force {}", n - 1);
}

/// A library smaller than `brute_below` is ranked by brute force, and says so.
#[test]
fn small_libraries_are_ranked_by_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    let opts = indextree::BuildOptions { brute_below: 100, ..Default::default() };
    let built = common::build(dir.path(), common::synth_library(3, 6, 7), &opts);
    let lib = Library::load(&built.index).unwrap();
    assert!(lib.tree.settings.brute_force.as_deref().unwrap().contains("18 motions"));
    assert!(eval::search_kind(&lib.tree).starts_with("brute force"));
    for q in 0..lib.len() {
        let tree = lib.query_id(q, &QueryOptions::default()).unwrap();
        let brute = lib.query_id(q, &QueryOptions { brute: true, ..Default::default() }).unwrap();
        assert_eq!(tree, brute, "query {q}");
    }
}

/// A library opened on demand reads a motion only when a query measures
/// it, and answers every query as the library read whole does: the
/// bounded tree's search, brute force and paging on, and the paper tree's
/// descent (its L1…L5 sequences), for every member.
#[test]
fn a_library_read_on_demand_answers_as_one_read_whole() {
    let bounded = indextree::BuildOptions { brute_below: 0, ..indextree::BuildOptions::default() };
    for (tree, n) in [(bounded, 160), (common::small_tree(), 40)] {
        let dir = tempfile::tempdir().unwrap();
        common::build(dir.path(), common::synth_library(4, n / 4, 5), &tree);
        let index = dir.path().join("index.json");
        let whole = Library::load(&index).unwrap();
        let lazy = Library::open(&index).unwrap();
        assert_eq!(lazy.members_read(), 1, "only the first motion, for the library's features");
        lazy.query_id(7, &QueryOptions { top: 3, ..Default::default() }).unwrap();
        let after_one = lazy.members_read();
        assert!(after_one > 1 && after_one < lazy.len(), "{after_one} of {} read", lazy.len());
        for q in 0..whole.len() {
            for o in [
                QueryOptions { top: 5, ..Default::default() },
                QueryOptions { top: 4, brute: true, ..Default::default() },
                QueryOptions { top: 3, rank_all: true, ..Default::default() },
            ] {
                let (a, b) = (lazy.query_id(q, &o).unwrap(), whole.query_id(q, &o).unwrap());
                assert_eq!((a.hits, a.evals, a.reached), (b.hits, b.evals, b.reached), "query {q} {o:?}");
            }
            assert_eq!(lazy.keyframes(q).unwrap(), whole.keyframes(q).unwrap());
        }
        assert_eq!((lazy.spec.clone(), lazy.labels()), (whole.spec.clone(), whole.labels()));
    }
}

/// `text` with the first byte of its line `i` (0-based) a space.
fn blank_start(text: &str, i: usize) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[i].replace_range(0..1, " ");
    lines.iter().map(|l| format!("{l}\n")).collect()
}

/// The files an index's lines describe, changed after the build: a file of
/// another size is read whole (the answers as before); one of the same
/// size whose record at a span is not the motion the index lists there,
/// or not a record at all, fails the query that measures it, naming the
/// file and line, exit 2, and again for every later query.
#[test]
fn a_library_changed_since_its_index_is_read_whole_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let built = common::build(dir.path(), common::synth_library(2, 6, 9), &common::small_tree());
    let (mpath, kpath) = (dir.path().join("motions.jsonl"), dir.path().join("keyframes.jsonl"));
    let (motions, keyframes) = (std::fs::read_to_string(&mpath).unwrap(), std::fs::read_to_string(&kpath).unwrap());
    let brute = QueryOptions { top: 3, brute: true, ..Default::default() };
    let want = Library::load(&built.index).unwrap().query_id(0, &brute).unwrap().hits;
    std::fs::write(&mpath, format!("{motions}\n")).unwrap();
    let lib = Library::open(&built.index).unwrap();
    assert_eq!(lib.members_read(), lib.len(), "a file of another size is read whole");
    assert_eq!(lib.query_id(0, &brute).unwrap().hits, want);
    let (a, b) = (&built.motions[4].id, &built.motions[5].id);
    let cases = [
        (&mpath, motions.replacen(&format!("\"{a}\""), &format!("\"{b}\""), 1), "motions.jsonl:5: motion"),
        (&mpath, blank_start(&motions, 3), "motions.jsonl:4:"),
        (&kpath, keyframes.replacen(&format!("\"{a}\""), &format!("\"{b}\""), 1), "keyframes.jsonl:5: motion"),
    ];
    for (path, text, want) in cases {
        assert_eq!(text.len(), if path == &mpath { motions.len() } else { keyframes.len() });
        std::fs::write(&mpath, &motions).unwrap();
        std::fs::write(&kpath, &keyframes).unwrap();
        std::fs::write(path, text).unwrap();
        let lib = Library::open(&built.index).unwrap();
        for _ in 0..2 {
            let e = lib.query_id(0, &brute).unwrap_err();
            assert!(e.to_string().contains(want), "{e}");
            assert_eq!(e.exit_code(), motion_model::EXIT_BAD_INPUT);
        }
    }
}
