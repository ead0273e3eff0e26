//! `snake-cli animate`: the GIF's frame count, size and duration follow
//! the options, its first frame shows the body where the CSV puts it
//! (pixels checked against a view computed here from the documented rule),
//! and a bad output path or format is exit 2 with nothing written.

mod common;

use common::{repo, run_in, scratch, stderr};
use std::path::Path;

/// The colour `snake_plot::animate::BODY` draws links in.
const BODY: [u8; 3] = [30, 120, 50];
const PATH: [u8; 3] = [247, 201, 72];

struct Gif {
    width: u32,
    height: u32,
    /// RGB frames.
    frames: Vec<Vec<u8>>,
    /// Delays (1/100 s).
    delays: Vec<u16>,
}

fn read_gif(path: &Path) -> Gif {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut d = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (width, height) = (u32::from(d.width()), u32::from(d.height()));
    let (mut frames, mut delays) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(
            (u32::from(f.width), u32::from(f.height)),
            (width, height),
            "full frames"
        );
        frames.push(
            f.buffer
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
        );
        delays.push(f.delay);
    }
    Gif {
        width,
        height,
        frames,
        delays,
    }
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn gif_frames_size_duration_and_the_body_where_the_csv_puts_it() {
    let dir = scratch("animate-csv");
    let out = run_in(
        &[
            "run",
            repo().join("configs/paper.toml").to_str().unwrap(),
            "-o",
            "run.csv",
            "--set",
            "simulation.duration=2",
            "--set",
            "initial.heading_deg=0",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let (w, h, fps, speed) = (160u32, 120u32, 10.0, 2.0);
    let out = run_in(
        &[
            "animate", "run.csv", "-o", "a.gif", "--width", "160", "--height", "120", "--fps",
            "10", "--speed", "2",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let gif = read_gif(&dir.join("a.gif"));
    assert_eq!((gif.width, gif.height), (w, h));
    // 2 s of run at 2× and 10 frames/s: frames at t = 0, 0.2, …, 2.0.
    let frames = (2.0 * fps / speed) as usize + 1;
    assert_eq!(gif.frames.len(), frames);
    assert!(gif.delays.iter().all(|&d| d == 10), "{:?}", gif.delays);
    assert_eq!(
        gif.delays.iter().map(|&d| u32::from(d)).sum::<u32>(),
        10 * frames as u32
    );

    // The view by the documented rule: every link end of the shown span,
    // widened by max(5 % of the larger side, 2l), one scale, centred.
    let (header, rows) = csv_rows(&dir.join("run.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let n = 5;
    let l = 0.14;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for r in &rows {
        for i in 1..=n {
            let (x, y, th) = (
                r[col(&format!("x_{i}"))],
                r[col(&format!("y_{i}"))],
                r[col(&format!("theta_{i}"))],
            );
            for s in [-1.0, 1.0] {
                let (ex, ey) = (x + s * l * th.cos(), y + s * l * th.sin());
                x0 = x0.min(ex);
                x1 = x1.max(ex);
                y0 = y0.min(ey);
                y1 = y1.max(ey);
            }
        }
    }
    let margin = (0.05 * (x1 - x0).max(y1 - y0)).max(2.0 * l);
    let scale = (w as f64 / (x1 - x0 + 2.0 * margin)).min(h as f64 / (y1 - y0 + 2.0 * margin));
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let to_px = |x: f64, y: f64| {
        (
            w as f64 / 2.0 + (x - cx) * scale,
            h as f64 / 2.0 - (y - cy) * scale,
        )
    };

    let first = &gif.frames[0];
    let pixel = |c: i64, r: i64| {
        let i = ((r * w as i64 + c) * 3) as usize;
        [first[i], first[i + 1], first[i + 2]]
    };
    let r0 = &rows[0];
    // Each link's CM and the points halfway to its ends are body pixels.
    for i in 1..=n {
        let (x, y, th) = (
            r0[col(&format!("x_{i}"))],
            r0[col(&format!("y_{i}"))],
            r0[col(&format!("theta_{i}"))],
        );
        for s in [-0.5, 0.0, 0.5] {
            let (c, r) = to_px(x + s * l * th.cos(), y + s * l * th.sin());
            assert_eq!(
                pixel(c.round() as i64, r.round() as i64),
                BODY,
                "link {i} at s = {s}: pixel ({c:.1}, {r:.1})"
            );
        }
    }
    // Every body pixel is near the body of the first row: within half the
    // line width (links are drawn 0.3 link lengths wide) and 2 px of
    // rounding and round joints.
    let half_width = 0.15 * 2.0 * l * scale + 2.0;
    let segments: Vec<((f64, f64), (f64, f64))> = (1..=n)
        .map(|i| {
            let (x, y, th) = (
                r0[col(&format!("x_{i}"))],
                r0[col(&format!("y_{i}"))],
                r0[col(&format!("theta_{i}"))],
            );
            (
                to_px(x - l * th.cos(), y - l * th.sin()),
                to_px(x + l * th.cos(), y + l * th.sin()),
            )
        })
        .collect();
    let dist = |p: (f64, f64), (a, b): ((f64, f64), (f64, f64))| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
    };
    let mut body = 0;
    for r in 0..h as i64 {
        for c in 0..w as i64 {
            if pixel(c, r) == BODY {
                body += 1;
                let d = segments
                    .iter()
                    .map(|&s| dist((c as f64, r as f64), s))
                    .fold(f64::MAX, f64::min);
                assert!(
                    d <= half_width,
                    "body pixel ({c}, {r}) is {d:.1} px from the body"
                );
            }
        }
    }
    assert!(body > 20, "{body} body pixels");
    // The last frame's body is elsewhere (the snake moved): not the same image.
    assert_ne!(gif.frames[0], gif.frames[frames - 1]);
}

#[test]
fn a_guided_scenario_is_simulated_and_shows_its_path() {
    let dir = scratch("animate-scenario");
    let out = run_in(
        &[
            "animate",
            repo().join("configs/los_course.toml").to_str().unwrap(),
            "--set",
            "simulation.duration=3",
            "-o",
            "b.gif",
            "--width",
            "120",
            "--height",
            "90",
            "--fps",
            "5",
            "--speed",
            "3",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let gif = read_gif(&dir.join("b.gif"));
    assert_eq!((gif.width, gif.height, gif.frames.len()), (120, 90, 6));
    assert!(gif.delays.iter().all(|&d| d == 20));
    let path_pixels = gif.frames[0].chunks_exact(3).filter(|p| *p == PATH).count();
    assert!(path_pixels > 50, "{path_pixels} path pixels");
}

#[test]
fn a_bad_output_path_or_format_is_exit_2_with_nothing_written() {
    let dir = scratch("animate-bad");
    let paper = repo().join("configs/paper.toml");
    let paper = paper.to_str().unwrap();
    for args in [
        vec!["animate", paper, "-o", "snake.png"],
        vec!["animate", paper, "-o", "snake"],
        vec!["animate", paper, "-o", "no/such/dir/snake.gif"],
        vec!["animate", paper, "-o", "snake.gif", "--fps", "0"],
        vec!["animate", paper, "-o", "snake.gif", "--width", "10"],
        vec!["animate", paper, "-o", "snake.gif", "--speed", "-1"],
        vec!["animate", paper, "-o", "snake.gif", "--start", "100"],
        vec![
            "animate",
            paper,
            "-o",
            "snake.gif",
            "--set",
            "robot.links=1",
        ],
        vec!["animate", "missing.toml", "-o", "snake.gif"],
    ] {
        let out = run_in(&args, &dir);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("error"), "{args:?}");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
}

/// With ffmpeg (and ffprobe) on PATH, `.mp4` is an H.264 video with the
/// frames asked for (its width padded to even); without, it is exit 2.
#[test]
fn mp4_through_ffmpeg_when_it_is_on_path() {
    let dir = scratch("animate-mp4");
    let paper = repo().join("configs/paper.toml");
    let args = [
        "animate",
        paper.to_str().unwrap(),
        "-o",
        "s.mp4",
        "--end",
        "3",
        "--fps",
        "10",
        "--width",
        "321",
        "--height",
        "200",
    ];
    let has = |tool: &str| {
        std::process::Command::new(tool)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let out = run_in(&args, &dir);
    if !has("ffmpeg") {
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains("ffmpeg"));
        return;
    }
    assert!(out.status.success(), "{}", stderr(&out));
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["s.mp4"], "no temporary file is left");
    if !has("ffprobe") {
        return;
    }
    let probe = std::process::Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=codec_name,nb_read_frames,width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(dir.join("s.mp4"))
        .output()
        .unwrap();
    let text = String::from_utf8(probe.stdout).unwrap();
    assert_eq!(
        text.trim(),
        "h264,322,200,31",
        "3 s at 10 frames/s: 31 frames"
    );
}
