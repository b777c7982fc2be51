//! The figures' public API end to end: files written, degenerate and extreme data.

use super::canvas::with_ext;
use super::*;
use ppsmc_engine::sweep::{HeatmapFigure, HistogramFigure, LineFigure};

fn trace(n: usize) -> Trace {
    let mut tr = Trace::default();
    for k in 0..n {
        let t = k as f64 * 0.01;
        tr.t.push(t);
        tr.e1.push((2.0 * t).cos() * (-0.5 * t).exp());
        tr.e2.push(-(2.0 * t).sin());
        tr.u.push(t.sin());
        tr.rho.push(2.15 * (-1.4 * t).exp() + 0.35);
    }
    tr
}

/// The PNG and SVG of the figures `f2`, `f1`, `l` and `h` in `dir` are all written.
fn assert_four_figures(dir: &std::path::Path) {
    for name in ["f2", "f1", "l", "h"] {
        for ext in ["png", "svg"] {
            let p = with_ext(&dir.join(name), ext);
            let len = std::fs::metadata(&p).map_or(0, |m| m.len());
            assert!(len > 1000, "{}: {len} bytes", p.display());
        }
    }
}

/// The longest run of digits and dots in the text content of an SVG (its lines that
/// are not tags).
fn longest_number_in_text(svg: &str) -> usize {
    let mut longest = 0;
    for line in svg.lines().filter(|l| !l.trim_start().starts_with('<')) {
        let mut run = 0;
        for c in line.chars() {
            run = if c.is_ascii_digit() || c == '.' {
                run + 1
            } else {
                0
            };
            longest = longest.max(run);
        }
    }
    longest
}

#[test]
fn empty_trace_is_an_error() {
    let dir = std::env::temp_dir().join(format!("ppsmc-plots-empty-{}", std::process::id()));
    let empty = Trace::default();
    let s = [Series::new("empty", &empty, 0)];
    assert!(second_order_figure(&dir.join("f2"), &Meta::new("t"), &s).is_err());
    assert!(first_order_figure(&dir.join("f1"), &Meta::new("t"), &s, &[]).is_err());
    assert!(second_order_figure(&dir.join("f2"), &Meta::new("t"), &[]).is_err());
    assert!(sweep_line(&dir.join("l"), "t", "x", "y", &[], &[], &[], &[]).is_err());
    assert!(sweep_heatmap(&dir.join("h"), "t", "x", "y", "z", &[1.0], &[1.0], &[]).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn writes_png_and_svg_and_skips_non_finite() {
    let dir = std::env::temp_dir().join(format!("ppsmc-plots-ok-{}", std::process::id()));
    let mut tr = trace(300);
    tr.e1[10] = f64::NAN;
    tr.e2[20] = f64::INFINITY;
    let s = [Series::new("run", &tr, 1)];
    second_order_figure(&dir.join("f2"), &Meta::new("Fig 2"), &s).unwrap();
    first_order_figure(&dir.join("f1"), &Meta::new("Fig 1"), &s, &["a note".into()]).unwrap();
    sweep_line(
        &dir.join("l"),
        "sweep",
        "c [-]",
        "J [-]",
        &[1.0, 2.0, 3.0],
        &[1.0, f64::NAN, 2.0],
        &[0.5, 1.0, 1.5],
        &[1.5, 2.0, 2.5],
    )
    .unwrap();
    sweep_heatmap(
        &dir.join("h"),
        "grid",
        "a",
        "b",
        "z",
        &[1.0, 2.0],
        &[0.1, 0.2, 0.3],
        &[vec![1.0, 2.0, 3.0], vec![4.0, f64::NAN, 6.0]],
    )
    .unwrap();
    assert_four_figures(&dir);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let dir = std::env::temp_dir().join(format!("ppsmc-plots-degen-{}", std::process::id()));
    let one = trace(1);
    let mut nan = trace(50);
    nan.e1.iter_mut().for_each(|v| *v = f64::NAN);
    nan.e2.iter_mut().for_each(|v| *v = f64::NAN);
    let mut huge = trace(200);
    huge.e1[150] = 1e12;
    let s = [
        Series::new("one point", &one, 2),
        Series::new("all NaN", &nan, 3),
        Series::new("blow-up", &huge, 4),
    ];
    second_order_figure(&dir.join("f2"), &Meta::new("degenerate"), &s).unwrap();
    second_order_figure(&dir.join("f2b"), &Meta::new("one"), &s[..1]).unwrap();
    second_order_figure(&dir.join("f2c"), &Meta::new("nan"), &s[1..2]).unwrap();
    first_order_figure(
        &dir.join("f1"),
        &Meta::new("degenerate"),
        &s,
        &[String::new()],
    )
    .unwrap();
    sweep_line(
        &dir.join("l"),
        "one",
        "x",
        "y",
        &[1.0],
        &[2.0],
        &[1.0],
        &[3.0],
    )
    .unwrap();
    sweep_line(
        &dir.join("l2"),
        "nan",
        "x",
        "y",
        &[1.0, 2.0],
        &[f64::NAN; 2],
        &[f64::NAN; 2],
        &[f64::NAN; 2],
    )
    .unwrap();
    sweep_heatmap(
        &dir.join("h"),
        "one",
        "x",
        "y",
        "z",
        &[1.0],
        &[2.0],
        &[vec![3.0]],
    )
    .unwrap();
    sweep_heatmap(
        &dir.join("h2"),
        "nan",
        "x",
        "y",
        "z",
        &[1.0],
        &[2.0],
        &[vec![f64::NAN]],
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `f` on a thread; fails instead of hanging if it takes longer than a minute.
fn within_a_minute(what: &str, f: impl FnOnce() -> Result<()> + Send + 'static) {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f().map_err(|e| format!("{e:#}")));
    });
    match rx.recv_timeout(std::time::Duration::from_secs(60)) {
        Ok(r) => r.unwrap_or_else(|e| panic!("{what}: {e}")),
        Err(_) => panic!("{what}: still drawing after 60 s (hang)"),
    }
}

#[test]
fn extreme_values_render_and_finish() {
    let dir = tempfile::tempdir().unwrap();
    // rho0 = 1e308: the envelope ±1e308 (its span overflows to infinity) around a
    // trace that blows up to 1e199.
    let mut tr = trace(400);
    for (k, v) in tr.rho.iter_mut().enumerate() {
        *v = 1e308 * (-(k as f64) * 1e-3).exp();
    }
    for k in 0..tr.t.len() {
        let g = 10f64.powf(k as f64 / 2.0).min(1.97e199);
        tr.e1[k] *= g;
        tr.e2[k] = -tr.e2[k] * g;
        tr.u[k] = if k % 2 == 0 { g } else { -g };
    }
    tr.e1[7] = f64::MAX;
    tr.u[9] = -f64::MAX;
    let mut other = trace(400);
    other.e1[100] = f64::INFINITY;
    let traces: &'static [Trace] = Box::leak(Box::new([tr, other]));
    let stem = dir.path().to_path_buf();
    let series = || {
        vec![
            Series::new("blow-up", &traces[0], 5),
            Series::new("tame", &traces[1], 6),
        ]
    };
    let d = stem.clone();
    within_a_minute("second_order_figure", move || {
        second_order_figure(&d.join("f2"), &Meta::new("rho0 = 1e308"), &series())
    });
    let d = stem.clone();
    within_a_minute("first_order_figure", move || {
        first_order_figure(&d.join("f1"), &Meta::new("rho0 = 1e308"), &series(), &[])
    });
    let d = stem.clone();
    within_a_minute("sweep_line", move || {
        sweep_line(
            &d.join("l"),
            "huge",
            "x",
            "y",
            &[1.0, 1e308, -1e308],
            &[1e199, -f64::MAX, 0.0],
            &[-1e308, -f64::MAX, -1.0],
            &[1e308, f64::MAX, 1.0],
        )
    });
    let d = stem.clone();
    within_a_minute("sweep_heatmap", move || {
        sweep_heatmap(
            &d.join("h"),
            "huge",
            "x",
            "y",
            "z",
            &[1.0, 2.0],
            &[1e300, 1e308],
            &[vec![-f64::MAX, 1e199], vec![f64::MAX, f64::NAN]],
        )
    });
    assert_four_figures(&stem);
    // Tick labels are short: no 90-digit decimals in the vector figure.
    let svg = std::fs::read_to_string(with_ext(&stem.join("f2"), "svg")).unwrap();
    let longest_number = longest_number_in_text(&svg);
    assert!(
        longest_number < 10,
        "a {longest_number}-character number in a label"
    );
    assert!(
        svg.contains("e307") || svg.contains("e300"),
        "scientific ticks"
    );
}

#[test]
fn violation_intervals_and_dash_patterns() {
    let mut tr = Trace::default();
    for (k, e) in [0.5, 1.2, 1.5, 0.5, 0.2, 2.0, 3.0].iter().enumerate() {
        tr.t.push(k as f64);
        tr.e1.push(*e);
        tr.rho.push(1.0);
    }
    let s = Series::new("v", &tr, 0);
    assert_eq!(runs::violations(&s), vec![(1.0, 3.0), (5.0, 6.0)]);
    assert_eq!(runs::Dash::of(0), runs::Dash::Solid);
    assert_ne!(runs::Dash::of(1), runs::Dash::of(2));
    assert_eq!(runs::Dash::of(5), runs::Dash::of(1));
    let stopped = Series::new("v", &tr, 1).stopped(Stop::NonFinite { t: 2.5 });
    assert_eq!(runs::exit_time(&stopped), Some(2.5));
    assert_eq!(runs::exit_time(&s), None);
}

#[test]
fn legend_lists_controllers_once_and_initial_conditions_when_several() {
    let tr = trace(50);
    let series = [
        Series::new("A", &tr, 0).initial(0, "e(0) = [1, 0]"),
        Series::new("B", &tr, 1).initial(0, "e(0) = [1, 0]"),
        Series::new("A", &tr, 0).initial(1, "e(0) = [0.5, 0]"),
        Series::new("B", &tr, 1)
            .initial(1, "e(0) = [0.5, 0]")
            .stopped(Stop::NonFinite { t: 0.2 }),
    ];
    let labels: Vec<String> = runs::entries(&series, "e1")
        .into_iter()
        .map(|e| e.label)
        .collect();
    assert_eq!(labels.iter().filter(|l| *l == "A").count(), 1);
    assert!(labels.iter().any(|l| l == "e(0) = [0.5, 0]"));
    assert!(labels.iter().any(|l| l.contains("stopped")));
    let one = runs::entries(&series[..2], "e1");
    assert!(!one.iter().any(|e| e.label.starts_with("e(0)")));
}

#[test]
fn sweep_figures_with_references_and_the_histogram_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let line = LineFigure {
        x_label: "controllers.ppf.c".into(),
        y_label: "J_peak".into(),
        xs: vec![0.5, 1.0, 2.0],
        median: vec![1.5, 1.1, 0.8],
        min: vec![1.4, 1.0, 0.7],
        max: vec![1.6, 1.2, 0.9],
        x_words: Some("surface slope c".into()),
        y_ref: Some(1.0),
        threshold: Some(1.4),
    };
    line_figure(&dir.path().join("l"), "line", &line).unwrap();
    let heat = HeatmapFigure {
        x_label: "controllers.ppf.c".into(),
        y_label: "ppf.lambda".into(),
        z_label: "max J_peak".into(),
        xs: vec![1.0, 2.0],
        ys: vec![0.5, 1.0, 1.5],
        values: vec![vec![0.5, 1.2, f64::NAN], vec![0.8, 0.9, 1.5]],
        x_words: Some("surface slope c".into()),
        y_words: Some("PPF decay rate lambda".into()),
        contour: Some(1.0),
    };
    heatmap_figure(&dir.path().join("h"), "heat", &heat).unwrap();
    let hist = HistogramFigure {
        x_label: "J_peak".into(),
        values: (0..500).map(|k| f64::from(k) / 480.0).collect(),
        worst: Some((500.0 / 480.0, 499)),
        reference: Some(1.0),
    };
    histogram_figure(&dir.path().join("m"), "mc", &hist).unwrap();
    for name in ["l", "h", "m"] {
        let svg = std::fs::read_to_string(with_ext(&dir.path().join(name), "svg")).unwrap();
        assert!(svg.len() > 1000, "{name}");
        if name != "m" {
            assert!(svg.contains("controllers.ppf.c"), "{name}: key path shown");
            assert!(svg.contains("surface slope c"), "{name}: words shown");
        }
    }
    let empty = HistogramFigure {
        values: vec![f64::NAN],
        ..hist
    };
    assert!(histogram_figure(&dir.path().join("e"), "e", &empty).is_err());
}

#[test]
fn png_text_keeps_the_left_side_bearing() {
    use plotters::prelude::*;
    canvas::ensure_fonts().unwrap();
    // 'l' has a left side bearing of about 2.8 px at 30 px in DejaVu Sans; plotters' own
    // drawing puts its ink at the text position.
    let (w, h) = (60u32, 50u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = glyphs::Glyphs(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
        let style = canvas::font(30.0).into_text_style(&root);
        root.draw(&Text::new("l", (10, 5), style)).unwrap();
        root.present().unwrap();
    }
    let first_ink = (0..w)
        .find(|&x| (0..h).any(|y| buf[((y * w + x) * 3) as usize] < 128))
        .unwrap();
    assert!((12..=14).contains(&first_ink), "ink starts at {first_ink}");
}
