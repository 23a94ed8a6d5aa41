//! Does a free weight per (level, family) component generalise better
//! than `tune`'s product of a level weight and a family weight? Each fold
//! is fitted on the other folds (as `tune` does, at ρ = 1, 10 frames a
//! second) both ways and scored on its held-out groups (figures only):
//!
//!   cargo run --release -p tune --example component_weights -- MOTIONS_JSONL LABELS_CSV
//!
//! The free model relabels each component as a family of its own at one
//! level, so the same search fits 16 weights instead of 5 + 4.

use motion_model::Level;
use tune::matrices::{components, Setting};
use tune::search::{fit, map_of, Components, Ranking, Weights, STEPS};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (motions, _) = tune::cli::read_labelled(args[1].as_ref()).expect("a labelled motions.jsonl");
    let ids: Vec<String> = motions.iter().map(|m| m.id.clone()).collect();
    let labels: Vec<Option<String>> = motions.iter().map(|m| m.label.clone()).collect();
    let split = tune::groups::split(&ids, &labels, Some(args[2].as_ref()), None, 3).expect("a split");
    let families = motions[0].spec().names().into_iter().map(String::from).collect::<Vec<_>>();
    let setting = Setting { rate: 10.0, rho: 1.0, metric: elastic::Metric::Elastic };
    let product = components(&motions, &families, &setting, false).expect("matrices");
    let free = Components {
        n: product.n,
        comps: product
            .comps
            .iter()
            .map(|c| tune::search::Component {
                level: Level::L1,
                family: format!("{}@{:?}", c.family, c.level),
                sq: c.sq.clone(),
            })
            .collect(),
    };
    let free_names: Vec<String> = free.comps.iter().map(|c| c.family.clone()).collect();
    let all: Vec<usize> = (0..motions.len()).collect();
    let ranking = Ranking::DEFAULT;
    for (name, c, start) in
        [("level × family", &product, Weights::equal(&families)), ("per component", &free, Weights::equal(&free_names))]
    {
        let (mut train_sum, mut val_sum) = (0.0, 0.0);
        for f in 0..split.folds {
            let (val, train): (Vec<usize>, Vec<usize>) = all.iter().partition(|&&i| split.fold[i] == f);
            let fitted = fit(c, &labels, &train, &start, ranking, &STEPS);
            train_sum += fitted.map;
            val_sum += map_of(c, &fitted.weights, &labels, &val, &all, ranking).unwrap_or(0.0);
        }
        let k = split.folds as f64;
        println!("{name}: train {:.3}, validation {:.3} ({} components)", train_sum / k, val_sum / k, c.comps.len());
    }
}
