//! Loaders: round trips through every format, and clear errors on bad files.

use std::io::Write;

use lfd_core::io::{self, csv, mat, npy};
use lfd_core::letters::letter_demos;
use lfd_core::{LfdError, Trajectory};

fn close(a: &Trajectory, b: &Trajectory, tol: f64) -> bool {
    (a.positions() - b.positions()).abs().max() < tol && (a.times()[1] - b.times()[1]).abs() < tol
}

#[test]
fn csv_round_trip_keeps_demos_and_velocities() {
    let demos = letter_demos('G', 3, 5).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.csv");
    csv::write(&path, &demos).unwrap();
    let back = io::load_demos(&path).unwrap();
    assert_eq!(back.len(), 3);
    for (a, b) in demos.iter().zip(&back) {
        assert!(close(a, b, 1e-9));
        assert!((a.velocities() - b.velocities()).abs().max() < 1e-9);
    }
}

#[test]
fn csv_without_velocities_differences_positions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("line.csv");
    std::fs::write(&path, "# a line\nt,x,y,z\n0,0,0,0\n0.5,1,2,3\n1.0,2,4,6\n").unwrap();
    let d = &io::load_demos(&path).unwrap()[0];
    assert_eq!(d.dim(), 3);
    assert!((d.velocity(1)[2] - 6.0).abs() < 1e-12);
}

#[test]
fn csv_errors_name_the_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, "t,x,y\n0,0,0\n0.1,abc,0\n").unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(
        msg.contains("bad.csv") && msg.contains("line 3") && msg.contains("`x`"),
        "{msg}"
    );
    std::fs::write(&path, "x,y\n0,0\n").unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(msg.contains("no `t` column"), "{msg}");
    std::fs::write(&path, "t,x\n0,0\n0,1\n").unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(msg.contains("strictly increase"), "{msg}");
    std::fs::write(&path, "t,x\n0,0\n1,NaN\n").unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(msg.contains("not finite"), "{msg}");
}

#[test]
fn npy_round_trip_and_bad_dtype() {
    let demos = letter_demos('A', 2, 1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.npy");
    std::fs::write(&path, npy::to_bytes(&demos).unwrap()).unwrap();
    let back = io::load_demos(&path).unwrap();
    assert_eq!(back.len(), 2);
    assert!(close(&demos[1], &back[1], 1e-12));

    let mut bytes = npy::to_bytes(&demos).unwrap();
    let i = bytes.windows(3).position(|w| w == b"<f8").unwrap();
    bytes[i + 1..i + 3].copy_from_slice(b"i8");
    std::fs::write(&path, &bytes).unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(msg.contains("a.npy") && msg.contains("'descr'"), "{msg}");
    std::fs::write(&path, b"not numpy").unwrap();
    assert!(matches!(io::load_demos(&path), Err(LfdError::File { .. })));
}

#[test]
fn mat_letters_layout_round_trip() {
    let demos = letter_demos('G', 4, 2).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("G.mat");
    std::fs::write(&path, mat::to_bytes(&demos)).unwrap();
    let back = io::load_demos(&path).unwrap();
    assert_eq!(back.len(), 4);
    assert_eq!(back[0].dim(), 2);
    assert_eq!(back[0].len(), 200);
    assert!((back[0].times()[0] - 0.01).abs() < 1e-12);
    assert!((back[0].end_time() - 2.0).abs() < 1e-12);
    assert!((demos[3].positions() - back[3].positions()).abs().max() < 1e-12);
    assert!((demos[3].velocities() - back[3].velocities()).abs().max() < 1e-12);
}

#[test]
fn compressed_mat_is_read() {
    // A MATLAB -v7 file stores each variable as an miCOMPRESSED element: zlib of the miMATRIX.
    let demos = letter_demos('A', 2, 3).unwrap();
    let plain = mat::to_bytes(&demos);
    let (header, body) = plain.split_at(128);
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(body).unwrap();
    let z = enc.finish().unwrap();
    let mut bytes = header.to_vec();
    bytes.extend_from_slice(&15u32.to_le_bytes());
    bytes.extend_from_slice(&(z.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&z);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("A.mat");
    std::fs::write(&path, &bytes).unwrap();
    let back = io::load_demos(&path).unwrap();
    assert_eq!(back.len(), 2);
    assert!((demos[1].positions() - back[1].positions()).abs().max() < 1e-12);
}

#[test]
fn truncated_or_foreign_mat_is_a_clear_error() {
    let demos = letter_demos('A', 1, 3).unwrap();
    let bytes = mat::to_bytes(&demos);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mat");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(
        msg.contains("cut.mat") && msg.contains("past the end"),
        "{msg}"
    );
    std::fs::write(&path, vec![0u8; 200]).unwrap();
    let msg = io::load_demos(&path).unwrap_err().to_string();
    assert!(msg.contains("not a MATLAB 5"), "{msg}");
}

#[test]
fn unknown_extension_and_missing_file() {
    let msg = io::load_demos(std::path::Path::new("/nonexistent/demos.csv"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("/nonexistent/demos.csv"), "{msg}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.txt");
    std::fs::write(&path, "x").unwrap();
    assert!(
        io::load_demos(&path)
            .unwrap_err()
            .to_string()
            .contains(".csv, .npy or .mat")
    );
}

/// NPY bytes (version 1) with `header` as the header dictionary and `data` after it.
fn npy_with_header(header: &str, data: &[u8]) -> Vec<u8> {
    let mut text = header.to_string();
    while !(10 + text.len() + 1).is_multiple_of(64) {
        text.push(' ');
    }
    text.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(text.len() as u16).to_le_bytes());
    bytes.extend_from_slice(text.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

#[test]
fn hostile_npy_shapes_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("h.npy");
    for (shape, expected) in [
        ("()", "expected (N, 1+O)"),
        (")", "malformed"),
        ("é(3, 2)", "malformed"),
        ("(3, é)", "is not a size"),
        ("(3074457345618258603, 3, 2)", "needs more than"),
        ("(18446744073709551615, 2)", "needs more than"),
    ] {
        let header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
        std::fs::write(&path, npy_with_header(&header, &[0; 48])).unwrap();
        let message = io::load_demos(&path).unwrap_err().to_string();
        assert!(
            message.contains("h.npy") && message.contains(expected),
            "{shape}: {message}"
        );
    }
}
