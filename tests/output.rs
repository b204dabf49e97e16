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

/// `-o /dev/null` (or a FIFO, a device) is written to, not replaced: renaming a finished
/// temporary file onto /dev/null would leave a regular file there, which every later
/// `> /dev/null` appends to and every reader of /dev/null then reads.
#[cfg(unix)]
#[test]
fn special_files_are_written_in_place_and_symlinks_followed() {
    use std::os::unix::fs::FileTypeExt;
    let null = std::path::Path::new("/dev/null");
    let is_device =
        |p: &std::path::Path| std::fs::metadata(p).is_ok_and(|m| m.file_type().is_char_device());
    if is_device(null) {
        symdyn::output::write_atomic(null, b"nothing").expect("writes");
        symdyn::output::draw_atomic(null, |p| {
            std::fs::write(p, b"a drawing").map_err(|e| e.to_string())
        })
        .expect("draws");
        let mut w =
            symdyn::output::SeriesWriter::create(null, &["t [s]".to_string()]).expect("creates");
        w.row(&[1.0]).expect("row");
        w.finish().expect("finishes");
        assert!(is_device(null), "/dev/null is no longer a device");
    }
    // A symlink to an output: the target gets the new contents, the link stays a link.
    let dir = tempfile::tempdir().expect("temp dir");
    let target = dir.path().join("real.csv");
    std::fs::write(&target, "old").expect("old file");
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).expect("symlink");
    symdyn::output::write_atomic(&link, b"new").expect("writes");
    assert!(std::fs::symlink_metadata(&link)
        .expect("link")
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_to_string(&target).expect("target"), "new");
}
