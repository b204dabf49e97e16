//! Sweeps over a grid, on one machine and in shards: `symdyn sweep --shard K/N` on three
//! "machines" and `symdyn sweep-merge` give the one-machine CSV row for row (every
//! column but the measured `wall` and `real_time_factor`), and a merge refuses a sweep
//! with a shard missing or unfinished.

use std::path::Path;
use std::process::Command;

use symdyn::sweep::{Axis, Grid, Shard};

fn symdyn() -> Command {
    Command::new(env!("CARGO_BIN_EXE_symdyn"))
}

const ARGS: [&str; 11] = [
    "sweep",
    "step_steer_30",
    "--param",
    "speed_kmh=40:60:3",
    "--param",
    "params.mu=0.6:0.9:2",
    "--set",
    "duration=0.6",
    "--set",
    "steer.t_start=0.1",
    "--variant=dugoff",
];

/// The rows without the timing columns.
fn rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head: Vec<String> = r
        .headers()
        .expect("header")
        .iter()
        .map(str::to_string)
        .collect();
    let timing: Vec<usize> = head
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("wall") || h.starts_with("real_time_factor"))
        .map(|(i, _)| i)
        .collect();
    let keep = |v: Vec<String>| -> Vec<String> {
        v.into_iter()
            .enumerate()
            .filter(|(i, _)| !timing.contains(i))
            .map(|(_, s)| s)
            .collect()
    };
    let recs = r
        .records()
        .map(|rec| keep(rec.expect("row").iter().map(str::to_string).collect()))
        .collect();
    (keep(head), recs)
}

#[test]
fn shards_merged_equal_the_one_machine_sweep() {
    let dir = tempfile::tempdir().expect("temp dir");
    let one = dir.path().join("one");
    let o = symdyn()
        .args(ARGS)
        .arg("--out")
        .arg(&one)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let single = one.join("step_steer_30_sweep_speed_kmh_params_mu.csv");
    let (head, want) = rows(&single);
    assert_eq!(want.len(), 6);
    // The step steer happened in every case (a yaw rate), and no case failed.
    assert!(want
        .iter()
        .all(|r| r[4].parse::<f64>().expect("peak_yaw_rate") > 1.0));
    assert!(want.iter().all(|r| r.last().is_some_and(String::is_empty)));
    assert_eq!(&head[..3], ["case", "speed_kmh", "params.mu"]);
    // The first key slowest.
    let keys: Vec<(&str, &str)> = want
        .iter()
        .map(|r| (r[1].as_str(), r[2].as_str()))
        .collect();
    assert_eq!(
        keys,
        [
            ("40.0", "0.6"),
            ("40.0", "0.9"),
            ("50.0", "0.6"),
            ("50.0", "0.9"),
            ("60.0", "0.6"),
            ("60.0", "0.9")
        ]
    );
    let shards = dir.path().join("shards");
    for k in 0..3 {
        let o = symdyn()
            .args(ARGS)
            .args(["--shard", &format!("{k}/3"), "--out"])
            .arg(&shards)
            .output()
            .expect("runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // Before the merge: with shard 1 away, the merge names it.
    let away = dir.path().join("shard-1-of-3.json");
    std::fs::rename(shards.join("shard-1-of-3.json"), &away).expect("moved");
    let o = symdyn()
        .arg("sweep-merge")
        .arg(&shards)
        .output()
        .expect("runs");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("shards missing") && err.contains(": 1"),
        "{err}"
    );
    std::fs::rename(&away, shards.join("shard-1-of-3.json")).expect("moved back");

    let o = symdyn()
        .arg("sweep-merge")
        .arg(&shards)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let merged = shards.join("step_steer_30_sweep_speed_kmh_params_mu.csv");
    assert_eq!(rows(&merged), (head, want));

    // A shard that stopped half-way (its CSV short of its manifest) is refused.
    let part = shards.join("shard-2-of-3.csv");
    let text = std::fs::read_to_string(&part).expect("shard");
    let cut: Vec<&str> = text.lines().take(2).collect();
    std::fs::write(&part, cut.join("\n") + "\n").expect("cut");
    let o = symdyn()
        .arg("sweep-merge")
        .arg(&shards)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("did not finish"),
        "{err}"
    );
}

#[test]
fn the_case_list_is_a_function_of_the_grid() {
    let g = Grid::new(vec![
        "a=0:1:2".parse::<Axis>().expect("axis"),
        "b=10:30:3".parse().expect("axis"),
    ])
    .expect("grid");
    assert_eq!(g.len(), 6);
    let all: Vec<Vec<(String, f64)>> = (0..6).map(|i| g.case(i)).collect();
    assert_eq!(all[4], [("a".to_string(), 1.0), ("b".to_string(), 20.0)]);
    // Shards cover the cases once each, in order, for any count.
    for n in 1..=8 {
        let covered: Vec<usize> = (0..n)
            .flat_map(|k| Shard { index: k, count: n }.range(6))
            .collect();
        assert_eq!(covered, (0..6).collect::<Vec<_>>(), "{n} shards");
    }
    assert!("3/3".parse::<Shard>().is_err());
    assert!("0/0".parse::<Shard>().is_err());
    assert!(Grid::new(vec![]).is_err());
    let twice = Grid::new(vec![
        "a=0:1:2".parse().expect("axis"),
        "a=0:1:3".parse().expect("axis"),
    ]);
    assert!(twice.unwrap_err().contains("swept twice"));
    let big = Grid::new(vec![
        "a=0:1:1000".parse().expect("axis"),
        "b=0:1:1000".parse().expect("axis"),
    ]);
    assert!(big.unwrap_err().contains("at most"));
}
