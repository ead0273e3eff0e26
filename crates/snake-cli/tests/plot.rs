//! `snake-cli plot` and `sweep --plot`: the figures are written and are
//! valid PNG and SVG files of non-trivial size.

mod common;

use common::{run_in as snake, scratch as temp_dir, stderr};
use std::fs;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_snake-cli");

fn write_base(dir: &Path) {
    fs::write(
        dir.join("base.toml"),
        "[simulation]\nduration = 12.0\noutput_interval = 0.02\n",
    )
    .unwrap();
}

/// A PNG: the signature, an IHDR of the expected size, an IEND, and more
/// than `min_bytes` bytes (a blank image compresses to far less).
fn assert_png(path: &Path, width: u32, min_bytes: usize) {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > min_bytes,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!(w, width, "{}", path.display());
    assert!(h >= 300, "{}: height {h}", path.display());
    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
}

/// An SVG document with axis text in it.
fn assert_svg(path: &Path, texts: &[&str], min_bytes: usize) {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        text.len() > min_bytes,
        "{}: only {} bytes",
        path.display(),
        text.len()
    );
    assert!(text.contains("<svg"), "{}: not an SVG", path.display());
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{}: truncated",
        path.display()
    );
    assert!(
        text.contains("<polyline") || text.contains("<path"),
        "{}: no lines",
        path.display()
    );
    for t in texts {
        assert!(text.contains(t), "{}: no text `{t}`", path.display());
    }
}

#[test]
fn plot_run_writes_the_four_run_figures() {
    let dir = temp_dir("run");
    write_base(&dir);
    let out = snake(
        &["plot", "run", "base.toml", "-o", "figs", "--joints", "1,3"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let figs = dir.join("figs");
    for (stem, width, texts) in [
        (
            "fig6_references",
            1400,
            ["reference link angles", "time t (s)"],
        ),
        ("fig7_cm_motion", 1500, ["forward velocity", "px (m)"]),
        ("fig8_tracking", 1400, ["joint 3", "error (°)"]),
        ("body_snapshots", 1500, ["to scale", "x (m)"]),
    ] {
        assert_png(&figs.join(format!("{stem}.png")), width, 20_000);
        assert_svg(&figs.join(format!("{stem}.svg")), &texts, 5_000);
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = fs::read_dir(&figs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn plot_run_rejects_a_joint_the_robot_does_not_have() {
    let dir = temp_dir("badjoint");
    write_base(&dir);
    let out = snake(
        &["plot", "run", "base.toml", "-o", "figs", "--joints", "5"],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("joints 1 to 4"), "{}", stderr(&out));
}

#[test]
fn sweep_plot_draws_metric_against_parameter_and_plot_sweep_redraws_it() {
    let dir = temp_dir("line");
    write_base(&dir);
    fs::write(
        dir.join("cn.toml"),
        "base = \"base.toml\"\ntitle = \"cn test\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [1, 2, 4, 8]\n",
    )
    .unwrap();
    let out = snake(
        &["sweep", "cn.toml", "-o", "cn.csv", "--plot", "figs"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_png(&dir.join("figs/cn.png"), 1500, 20_000);
    assert_svg(
        &dir.join("figs/cn.svg"),
        &[
            "cn test",
            "normal friction cn (N·s/m)",
            "mean forward velocity (m/s)",
        ],
        5_000,
    );

    let out = snake(
        &[
            "plot",
            "sweep",
            "cn.csv",
            "-o",
            "again",
            "--metric",
            "max_abs_py",
            "--format",
            "png",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_png(&dir.join("again/cn.png"), 750, 10_000);
    assert!(!dir.join("again/cn.svg").exists());

    let out = snake(
        &["plot", "sweep", "cn.csv", "--metric", "no_such_column"],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no_such_column"));
}

#[test]
fn a_grid_sweep_draws_heat_maps() {
    let dir = temp_dir("grid");
    write_base(&dir);
    fs::write(
        dir.join("grid.toml"),
        "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2, 4]\n\
         [[parameter]]\nkey = \"robot.links\"\nvalues = [3, 4, 5]\n",
    )
    .unwrap();
    let out = snake(
        &["sweep", "grid.toml", "-o", "grid.csv", "--plot", "figs"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    for m in ["mean_forward_velocity", "displacement_x"] {
        assert_png(
            &dir.join(format!("figs/grid_heatmap_{m}.png")),
            1300,
            20_000,
        );
        assert_svg(
            &dir.join(format!("figs/grid_heatmap_{m}.svg")),
            &["number of links n", "<rect"],
            5_000,
        );
    }
}

#[test]
fn a_missing_font_is_a_clear_error() {
    let dir = temp_dir("font");
    write_base(&dir);
    let out = Command::new(BIN)
        .args(["plot", "run", "base.toml", "-o", "figs"])
        .env("SNAKE_FONT", dir.join("no-such-font.ttf"))
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("no-such-font.ttf") && err.contains("fonts-dejavu-core"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // sweep --plot checks the font before running any case.
    fs::write(
        dir.join("s.toml"),
        "base = \"base.toml\"\n[[parameter]]\nkey = \"friction.cn\"\nvalues = [2]\n",
    )
    .unwrap();
    let out = Command::new(BIN)
        .args(["sweep", "s.toml", "-o", "s.csv", "--plot", "figs"])
        .env("SNAKE_FONT", dir.join("no-such-font.ttf"))
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(!dir.join("s.csv").exists());
}
