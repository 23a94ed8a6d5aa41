//! DTW equals dtaidistance 2.5.1 (`testdata/dtaidistance.json`, made by
//! `testdata/make_vectors.py`) to 1e-5 relative.

use elastic::{distance, MatchParams, Metric, Seq};
use serde_json::Value;

#[test]
fn dtw_equals_dtaidistance_vectors() {
    let text = include_str!("../testdata/dtaidistance.json");
    let v: Value = serde_json::from_str(text).unwrap();
    assert_eq!(v["generator"], "dtaidistance 2.5.1");
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.len() >= 10);
    let p = MatchParams { metric: Metric::Dtw, ..MatchParams::default() };
    let rows = |x: &Value| -> Vec<Vec<f64>> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect())
            .collect()
    };
    let mut nd = 0;
    for c in cases {
        let (a, b) = (Seq::from_rows(&rows(&c["a"])), Seq::from_rows(&rows(&c["b"])));
        nd += (a.dim() > 1) as usize;
        let want = c["distance"].as_f64().unwrap();
        for (x, y) in [(&a, &b), (&b, &a)] {
            let got = distance(x, y, &p);
            assert!((got - want).abs() <= 1e-5 * want.max(1e-9), "{}: {got} vs dtaidistance {want}", c["name"]);
        }
        let r = elastic::dtw_reference(&a, &b);
        assert!((r - want).abs() <= 1e-5 * want.max(1e-9), "{}: reference {r} vs {want}", c["name"]);
    }
    assert!(nd >= 5, "n-D cases are part of the contract");
}
