//! Output files appear complete or not at all: a failed or interrupted write keeps the
//! previous file and leaves no temporary behind.

use symdyn::output::{draw_atomic, write_atomic, SeriesWriter};

fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_failed_csv_keeps_the_previous_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    std::fs::write(&path, "t [s],x\n0.0,1.0\n").unwrap();
    let cols = vec!["t [s]".to_string(), "x".to_string()];
    let mut w = SeriesWriter::create(&path, &cols).unwrap();
    w.row(&[0.0, 2.0]).unwrap();
    // A row of the wrong width fails the write, as a full disk or a crash would.
    assert!(w.row(&[1.0]).is_err());
    drop(w);
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "t [s],x\n0.0,1.0\n"
    );
    assert_eq!(entries(dir.path()), ["run.csv"]);
    // A finished write replaces it.
    let mut w = SeriesWriter::create(&path, &cols).unwrap();
    w.row(&[0.0, 3.0]).unwrap();
    w.finish().unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "t [s],x\n0.0,3.0\n"
    );
    assert_eq!(entries(dir.path()), ["run.csv"]);
}

#[test]
fn a_failed_drawing_keeps_the_previous_picture() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plot.png");
    std::fs::write(&path, b"old picture").unwrap();
    let e = draw_atomic(&path, |tmp| {
        assert_eq!(tmp.extension().unwrap(), "png");
        std::fs::write(tmp, b"half a pict").unwrap();
        Err(format!("drawing {} failed", tmp.display()))
    })
    .unwrap_err();
    assert!(e.contains("plot.png") && !e.contains(".plot.png."), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"old picture");
    assert_eq!(entries(dir.path()), ["plot.png"]);
    write_atomic(&path, b"new picture").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new picture");
}
