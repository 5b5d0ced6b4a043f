//! Tests of the figure module: files, sizes, colours, gaps, log axes, errors, font.

use std::path::{Path, PathBuf};

use super::plan::FigurePlan;
use super::{colors, font, render, Axis, Figure, Panel, PlotError, RefLine, Rgb, Series};

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rbcflow-plot-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A decoded 8-bit RGB PNG.
struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
        let (w, h) = (be(16), be(20));
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut rgb = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!((info.width, info.height), (w, h));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        rgb.truncate(info.buffer_size());
        Image {
            width: w,
            height: h,
            rgb,
        }
    }
    fn at(&self, x: u32, y: u32) -> Rgb {
        let i = 3 * (y * self.width + x) as usize;
        Rgb(self.rgb[i], self.rgb[i + 1], self.rgb[i + 2])
    }
    /// Pixels of exactly `c` in columns `xs` and rows `ys`.
    fn count(&self, c: Rgb, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>) -> usize {
        xs.flat_map(|x| ys.clone().map(move |y| (x, y)))
            .filter(|&(x, y)| self.at(x, y) == c)
            .count()
    }
    fn count_all(&self, c: Rgb) -> usize {
        self.count(c, 0..self.width, 0..self.height)
    }
}

/// A hand check that `svg` is one well-formed XML element tree rooted at `<svg`:
/// tags balance, attribute values are quoted, and `&` only starts an entity.
fn check_svg(svg: &str) {
    let body = svg.trim_start();
    let body = match body.strip_prefix("<?xml") {
        Some(rest) => rest[rest.find("?>").expect("xml declaration closes") + 2..].trim_start(),
        None => body,
    };
    assert!(
        body.starts_with("<svg"),
        "SVG starts with <svg: {}",
        &body[..body.len().min(40)]
    );
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut rest = body;
    while let Some(open) = rest.find('<') {
        check_entities(&rest[..open]);
        rest = &rest[open..];
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").expect("comment closes") + 3..];
            continue;
        }
        // Find the tag's closing '>' outside quotes.
        let (mut quote, mut end) = (None, None);
        for (i, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '<') => panic!("'<' inside a tag: {}", &rest[..i]),
                (None, '>') => {
                    end = Some(i);
                    break;
                }
                _ => {}
            }
        }
        let end = end.expect("tag closes");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "closing tag matches"
            );
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        assert!(!name.is_empty(), "tag has a name: <{tag}>");
        if stack.is_empty() {
            roots += 1;
        }
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    check_entities(rest);
    assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    assert_eq!(roots, 1, "one root element");
}

fn check_entities(text: &str) {
    for (i, _) in text.match_indices('&') {
        let tail = &text[i..];
        let ok = ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;", "&#"]
            .iter()
            .any(|e| tail.starts_with(e));
        assert!(ok, "bare '&' in {}", &tail[..tail.len().min(20)]);
    }
}

fn wave(phase: f64) -> Vec<(f64, f64)> {
    (0..=60)
        .map(|i| i as f64 * 0.1)
        .map(|t| (t, (t + phase).sin()))
        .collect()
}

fn two_panels() -> Figure {
    let a = Panel::new(Axis::linear("t*"), Axis::linear("θ/π"))
        .letter("(a)")
        .title("tumbling, λ = 6.67")
        .series(Series::line(colors::CAPSULE, wave(0.0)).label("capsule"))
        .series(Series::dashed(colors::VESICLE_CAPSULE, wave(1.0)).label("vesicle-capsule"))
        .series(Series::points(colors::CAPSULE_CAPSULE, wave(2.0)).label("capsule-capsule"))
        .series(Series::line_points(colors::VESICLE, wave(3.0)).label("vesicle"))
        .legend(true);
    let b = Panel::new(Axis::log("Ca"), Axis::linear("D"))
        .letter("(b)")
        .series(Series::line_points(
            colors::CAPSULE,
            [(1e-3, 0.1), (1e-2, 0.2), (1e-1, 0.35), (1.0, 0.5)],
        ))
        .ref_line(RefLine::vertical(5e-3, colors::GREY).label("table 1"));
    Figure::new(1, 2)
        .title("Sample: ε, φ, γ")
        .caption_note("Synthetic data.")
        .panel(a)
        .panel(b)
}

#[test]
fn two_panel_figure_writes_png_and_svg_of_the_requested_size() {
    let dir = scratch("two");
    let (png, svg) = (dir.join("nested/fig.png"), dir.join("other/fig.svg"));
    let fig = two_panels();
    let started = std::time::Instant::now();
    render(&fig, &png, &svg).unwrap();
    eprintln!("two-panel PNG + SVG in {:?}", started.elapsed());
    let img = Image::read(&png);
    assert_eq!((img.width, img.height), fig.pixel_size());
    assert_eq!(img.width, 2 * 480);
    assert!(img.height > 360, "title and note strips add height");
    assert!(
        img.count_all(Rgb(255, 255, 255)) < (img.width * img.height) as usize,
        "not blank"
    );
    for c in [
        colors::VESICLE,
        colors::CAPSULE,
        colors::VESICLE_CAPSULE,
        colors::CAPSULE_CAPSULE,
    ] {
        assert!(img.count_all(c) > 20, "series colour {c:?} present");
    }
    let text = std::fs::read_to_string(&svg).unwrap();
    check_svg(&text);
    for label in ["θ/π", "t*", "capsule-capsule", "(a)", "table 1", "10⁻²"] {
        assert!(text.contains(label), "SVG has the text {label}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn data_beyond_a_given_range_is_returned_with_its_extent() {
    let dir = scratch("clipped");
    let (png, svg) = (dir.join("c.png"), dir.join("c.svg"));
    let linear = Panel::new(Axis::linear("x").range(0.0, 1.0), Axis::linear("y"))
        .letter("(a)")
        .series(Series::line(colors::BLACK, [(0.0, 1.0), (1.0, 2.0)]).label("inside"))
        .series(Series::line(colors::CAPSULE, [(-0.5, 1.0), (2.0, 1.5)]).label("wide"));
    // On a log axis a value <= 0 is not data (a gap), not data beyond the range.
    let log = Panel::new(Axis::linear("x"), Axis::log("y").range(1.0, 100.0))
        .series(Series::points(colors::BLACK, [(0.0, 0.0), (1.0, 50.0)]))
        .series(Series::points(colors::CAPSULE, [(0.0, 2.0), (1.0, 1000.0)]));
    // equal_aspect widens x in a wide panel: x = 1.5 is inside the range drawn.
    let wide = Panel::new(
        Axis::linear("x").range(-1.0, 1.0),
        Axis::linear("y").range(-1.0, 1.0),
    )
    .equal_aspect(true)
    .series(Series::line(colors::BLACK, [(-1.5, 0.0), (1.5, 0.5)]));
    let fig = Figure::new(1, 3)
        .panel_size(800, 400)
        .panel(linear)
        .panel(log)
        .panel(wide);
    let clipped = render(&fig, &png, &svg).unwrap();
    assert_eq!(clipped.len(), 2, "{clipped:?}");
    let (a, b) = (&clipped[0], &clipped[1]);
    assert_eq!(
        (a.panel, a.letter.as_deref(), a.series.as_str()),
        (0, Some("(a)"), "wide")
    );
    assert_eq!((a.axis, a.data, a.range), ("x", (-0.5, 2.0), (0.0, 1.0)));
    assert_eq!((b.panel, b.series.as_str(), b.axis), (1, "series 1", "y"));
    assert_eq!((b.data, b.range), ((2.0, 1000.0), (1.0, 100.0)));
    assert_eq!(
        a.to_string(),
        "(a): wide spans x = -0.5000 to 2.0000, beyond the x range [0.0000, 1.0000]"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_panel_without_drawable_data_is_an_error_and_nothing_is_written() {
    let dir = scratch("empty");
    let (png, svg) = (dir.join("e.png"), dir.join("e.svg"));
    let good = Panel::new(Axis::linear("x"), Axis::linear("y"))
        .series(Series::line(colors::BLACK, wave(0.0)));
    let empties = [
        Panel::new(Axis::linear("x"), Axis::linear("y")),
        Panel::new(Axis::linear("x"), Axis::linear("y"))
            .series(Series::line(colors::BLACK, [(f64::NAN, 1.0)])),
        Panel::new(Axis::log("x"), Axis::linear("y"))
            .series(Series::points(colors::BLACK, [(0.0, 1.0), (-1.0, 2.0)])),
        Panel::new(Axis::linear("x").range(10.0, 11.0), Axis::linear("y"))
            .series(Series::points(colors::BLACK, wave(0.0)))
            .ref_line(RefLine::vertical(10.5, colors::GREY)),
    ];
    for empty in empties {
        let fig = Figure::new(1, 2).panel(good.clone()).panel(empty);
        let err = render(&fig, &png, &svg).unwrap_err();
        assert!(matches!(err, PlotError::EmptyPanel { panel: 1 }), "{err}");
    }
    assert!(!dir.exists(), "no file or directory written");
}

/// A legend panel (no axes, both ranges given, labelled series without points) draws its
/// legend; the same panel with its axes on, or with an unlabelled series, is still empty.
#[test]
fn a_legend_panel_draws_only_its_legend() {
    let dir = scratch("legend");
    let (png, svg) = (dir.join("l.png"), dir.join("l.svg"));
    let good = Panel::new(Axis::linear("x"), Axis::linear("y"))
        .series(Series::line(colors::BLACK, wave(0.0)));
    let key = |axes: bool, labelled: bool| {
        let mut p = Panel::new(
            Axis::linear("").range(0.0, 1.0),
            Axis::linear("").range(0.0, 1.0),
        )
        .legend(true);
        p.axes = axes;
        let s = Series::points(colors::BLACK, std::iter::empty());
        p.series(if labelled { s.label("setting A") } else { s })
    };
    let fig = Figure::new(1, 2)
        .panel(good.clone())
        .panel(key(false, true));
    render(&fig, &png, &svg).unwrap();
    assert!(std::fs::read_to_string(&svg).unwrap().contains("setting A"));
    for (axes, labelled) in [(true, true), (false, false)] {
        let fig = Figure::new(1, 2)
            .panel(good.clone())
            .panel(key(axes, labelled));
        let err = render(&fig, &png, &svg).unwrap_err();
        assert!(matches!(err, PlotError::EmptyPanel { panel: 1 }), "{err}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// `Panel::key` keeps each label once, in the style of its first series, drops unlabelled
/// series and every point, and draws as a legend panel: each label once in the SVG.
#[test]
fn a_key_draws_each_label_once_in_its_first_style() {
    let a = Series::line(colors::CAPSULE, wave(0.0)).label("capsule");
    let b = Series::dashed(colors::VESICLE, wave(1.0)).label("vesicle");
    let again = Series::points(colors::BLACK, wave(2.0)).label("capsule");
    let bare = Series::line(colors::BLACK, wave(3.0));
    let key = Panel::key([a.clone(), bare, b.clone(), again]);
    assert!(!key.axes && key.legend);
    let labels: Vec<_> = key.series.iter().map(|s| s.label.as_deref()).collect();
    assert_eq!(labels, [Some("capsule"), Some("vesicle")]);
    assert_eq!((key.series[0].mark, key.series[0].color), (a.mark, a.color));
    assert_eq!((key.series[1].mark, key.series[1].color), (b.mark, b.color));
    assert!(key.series.iter().all(|s| s.points.is_empty()));
    let dir = scratch("key");
    let (png, svg) = (dir.join("k.png"), dir.join("k.svg"));
    let data = Panel::new(Axis::linear("x"), Axis::linear("y"))
        .series(a)
        .series(b);
    render(&Figure::new(1, 2).panel(data).panel(key), &png, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches(">\ncapsule\n</text>").count(), 1, "{text}");
    assert_eq!(text.matches(">\nvesicle\n</text>").count(), 1);
    std::fs::remove_dir_all(dir).unwrap();
}

/// A legend panel's key sits inside its cell with its glyphs left of its labels, however
/// long the labels (a trade-off figure's key: a key wider than the plot box of an axes
/// panel was placed by plotters at a negative offset, clipped at the cell's edge, its
/// glyphs drawn over its labels); a key wider than its cell is refused by name.
#[test]
fn a_legend_panel_keeps_its_glyphs_beside_long_labels() {
    let dir = scratch("legend-long");
    let (png, svg) = (dir.join("l.png"), dir.join("l.svg"));
    let long = "N = 2, quadrature coarse, projected, J every step, tol 1e-2, cfl 0.5";
    let good = Panel::new(Axis::linear("x"), Axis::linear("y"))
        .series(Series::line(colors::BLACK, wave(0.0)));
    let key = |labels: &[&str]| {
        let mut p = Panel::new(
            Axis::linear("").range(0.0, 1.0),
            Axis::linear("").range(0.0, 1.0),
        )
        .legend(true);
        p.axes = false;
        labels.iter().fold(p, |p, l| {
            p.series(
                Series::new(super::Mark::OpenPoints, colors::CAPSULE, std::iter::empty()).label(*l),
            )
        })
    };
    // The trade-off figures' panels: 520 px wide.
    let fig = Figure::new(1, 3)
        .panel_size(520, 400)
        .panel(good.clone())
        .panel(key(&[long, "N = 3"]));
    render(&fig, &png, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    // The number after `name="` in an SVG element.
    let attr = |element: &str, name: &str| -> f64 {
        let at = element.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        element[at..].split('"').next().unwrap().parse().unwrap()
    };
    let label_at = text.find(long).expect("the long label is drawn");
    let label = &text[text[..label_at].rfind("<text").unwrap()..label_at];
    let frame_at = text[..label_at].rfind("<rect").unwrap();
    let frame = &text[frame_at..frame_at + text[frame_at..].find('>').unwrap()];
    let cell_width = fig.panel_size.0 as f64;
    let (left, width) = (attr(frame, "x"), attr(frame, "width"));
    println!(
        "key: box x = {left}, width {width}; label x = {}",
        attr(label, "x")
    );
    assert!(
        left >= cell_width && left + width <= 2.0 * cell_width,
        "the key's box ({left}, width {width}) leaves its cell [{cell_width}, {}]",
        2.0 * cell_width
    );
    assert!(
        attr(label, "x") >= left + 30.0,
        "the label starts at {} but the glyph area runs from {left} to {}",
        attr(label, "x"),
        left + 38.0
    );
    let wide = long.repeat(3);
    let fig = Figure::new(1, 3)
        .panel_size(520, 400)
        .panel(good)
        .panel(key(&[&wide]));
    let err = render(&fig, &png, &svg).unwrap_err();
    assert!(
        matches!(err, PlotError::Layout(ref m) if m.contains("legend needs")),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// An axes panel's legend larger than its plot box is refused by name (plotters would put
/// it at a negative offset, its glyphs over its labels), in width and in height; one that
/// fits is drawn.
#[test]
fn an_axes_panel_refuses_a_legend_larger_than_its_box() {
    let dir = scratch("legend-axes");
    let (png, svg) = (dir.join("a.png"), dir.join("a.svg"));
    let labelled = |labels: &[&str]| {
        labels.iter().enumerate().fold(
            Panel::new(Axis::linear("x"), Axis::linear("y")).legend(true),
            |p, (k, l)| p.series(Series::line(colors::CAPSULE, wave(k as f64)).label(*l)),
        )
    };
    let fits = Figure::new(1, 1)
        .panel_size(520, 400)
        .panel(labelled(&["capsule", "capsule-capsule"]));
    render(&fits, &png, &svg).unwrap();
    let long = "N = 2, quadrature coarse, projected, J every step, tol 1e-2, cfl 0.5";
    let wide = Figure::new(1, 1)
        .panel_size(520, 400)
        .panel(labelled(&[long, "N = 3"]));
    let err = render(&wide, &png, &svg).unwrap_err();
    assert!(
        matches!(err, PlotError::Layout(ref m) if m.contains("legend needs") && m.contains(long)),
        "{err}"
    );
    let rows: Vec<String> = (0..20).map(|k| format!("run {k}")).collect();
    let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
    let tall = Figure::new(1, 1)
        .panel_size(520, 300)
        .panel(labelled(&rows));
    let err = render(&tall, &png, &svg).unwrap_err();
    assert!(
        matches!(err, PlotError::Layout(ref m) if m.contains("for its rows")),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_non_finite_point_leaves_a_gap_in_the_line() {
    let dir = scratch("gap");
    let (png, svg) = (dir.join("g.png"), dir.join("g.svg"));
    let pts = [
        (0.0, 1.0),
        (1.0, 1.0),
        (2.0, f64::NAN),
        (3.0, 1.0),
        (4.0, 1.0),
    ];
    let panel = Panel::new(
        Axis::linear("x").range(0.0, 4.0),
        Axis::linear("y").range(-0.5, 2.0),
    )
    .series(Series::line(colors::VESICLE_CAPSULE, pts));
    let fig = Figure::single(panel);
    render(&fig, &png, &svg).unwrap();
    let img = Image::read(&png);
    let plan = FigurePlan::new(&fig).unwrap();
    let ((x0, y0), (w, h)) = plan.panels[0].plot;
    let col = |x: f64| (x0 as f64 + x / 4.0 * (w - 1) as f64) as u32;
    let rows = y0 as u32 + 2..(y0 as u32 + h - 2);
    let red = colors::VESICLE_CAPSULE;
    assert!(
        img.count(red, col(0.3)..col(0.7), rows.clone()) > 0,
        "line drawn where data is"
    );
    assert!(
        img.count(red, col(3.3)..col(3.7), rows.clone()) > 0,
        "line drawn after the gap"
    );
    assert_eq!(
        img.count(red, col(1.2)..col(2.8), rows),
        0,
        "nothing drawn across the NaN, at 0 or elsewhere"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn log_axes_ignore_non_positive_values_and_label_decades() {
    let dir = scratch("log");
    let (png, svg) = (dir.join("l.png"), dir.join("l.svg"));
    // (20, 0) is not drawable on the log y axis, so it does not widen the x range.
    let pts = [
        (-1.0, 1.0),
        (0.0, 2.0),
        (1e-3, 1e-2),
        (1e-1, 1.0),
        (10.0, 1e2),
        (20.0, 0.0),
    ];
    let panel = Panel::new(Axis::log("Ca"), Axis::log("energy"))
        .series(Series::line_points(colors::CAPSULE, pts));
    let fig = Figure::single(panel);
    let plan = FigurePlan::new(&fig).unwrap();
    let p = &plan.panels[0];
    assert!(
        p.x.0 > 5e-4 && p.x.0 < 1e-3 && p.x.1 > 10.0 && p.x.1 < 20.0,
        "x range {:?}",
        p.x
    );
    assert!(
        p.y.0 > 5e-3 && p.y.0 < 1e-2 && p.y.1 > 1e2 && p.y.1 < 2e2,
        "y range {:?}",
        p.y
    );
    assert_eq!(p.x_ticks.labels, ["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹"]);
    render(&fig, &png, &svg).unwrap();
    assert!(Image::read(&png).count_all(colors::CAPSULE) > 20);
    check_svg(&std::fs::read_to_string(&svg).unwrap());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unusable_axes_and_layouts_are_errors() {
    let data = || Series::line(colors::BLACK, wave(0.0));
    let with = |x: Axis, y: Axis| Figure::single(Panel::new(x, y).series(data()));
    let bad_axis = |fig: Figure| {
        matches!(
            FigurePlan::new(&fig).unwrap_err(),
            PlotError::BadAxis { panel: 0, .. }
        )
    };
    assert!(bad_axis(with(
        Axis::log("x").range(0.0, 1.0),
        Axis::linear("y")
    )));
    assert!(bad_axis(with(
        Axis::linear("x"),
        Axis::linear("y").range(1.0, -1.0)
    )));
    assert!(bad_axis(with(
        Axis::linear("x").range(0.0, f64::NAN),
        Axis::linear("y")
    )));
    let eq = Figure::single(
        Panel::new(Axis::log("x"), Axis::linear("y"))
            .series(data())
            .equal_aspect(true),
    );
    assert!(bad_axis(eq));
    let panel = Panel::new(Axis::linear("x"), Axis::linear("y")).series(data());
    let layout = |fig: Figure| matches!(FigurePlan::new(&fig).unwrap_err(), PlotError::Layout(_));
    assert!(layout(
        Figure::new(1, 1).panel(panel.clone()).panel(panel.clone())
    ));
    assert!(layout(Figure::new(0, 1)));
    assert!(layout(Figure::new(1, 1)));
    assert!(layout(Figure::single(panel.clone()).panel_size(10, 10)));
    let dir = scratch("path");
    let err = render(
        &Figure::single(panel),
        &dir.join("f.jpg"),
        &dir.join("f.svg"),
    )
    .unwrap_err();
    assert!(matches!(err, PlotError::Path { .. }), "{err}");
}

#[test]
fn equal_aspect_gives_both_axes_one_scale() {
    let circle: Vec<(f64, f64)> = (0..=64)
        .map(|i| i as f64 * std::f64::consts::TAU / 64.0)
        .map(|t| (t.cos(), t.sin()))
        .collect();
    let panel = Panel::new(Axis::linear("x*"), Axis::linear("y*"))
        .series(Series::line(colors::CAPSULE, circle))
        .equal_aspect(true);
    let fig = Figure::single(panel);
    let plan = FigurePlan::new(&fig).unwrap();
    let p = &plan.panels[0];
    let (_, (w, h)) = p.plot;
    let (ux, uy) = ((p.x.1 - p.x.0) / w as f64, (p.y.1 - p.y.0) / h as f64);
    assert!(
        (ux / uy - 1.0).abs() < 1e-12,
        "units per pixel {ux} vs {uy}"
    );
    assert!(
        p.x.1 - p.x.0 > p.y.1 - p.y.0,
        "the wide box shows more x than y"
    );
}

#[test]
fn text_uses_only_the_embedded_font() {
    use ab_glyph::Font;
    use plotters::style::IntoFont;
    font::ensure_registered().unwrap();
    // Every glyph the figures write is in the embedded font.
    let face = ab_glyph::FontRef::try_from_slice(font::DEJAVU_SANS).unwrap();
    for c in "θπλεφγμ*−×⊥∥≠≈ₛ⁰¹²³⁴⁵⁶⁷⁸⁹⁻ (a)t/D".chars() {
        assert_ne!(face.glyph_id(c).0, 0, "glyph for {c:?}");
    }
    // The registered family measures text; a family installed on this machine as a
    // system font ("DejaVu Sans" is, on the development machines) is not found: the
    // text path never looks at system fonts.
    let ours = (font::FAMILY, 15.0).into_font().box_size("θ/π");
    assert!(ours.is_ok_and(|(w, _)| w > 10));
    assert!(("DejaVu Sans", 15.0).into_font().box_size("θ/π").is_err());
    // Hence the same bytes on every machine.
    let dir = scratch("font");
    let fig = two_panels();
    render(&fig, &dir.join("1.png"), &dir.join("1.svg")).unwrap();
    render(&fig, &dir.join("2.png"), &dir.join("2.svg")).unwrap();
    assert_eq!(
        std::fs::read(dir.join("1.png")).unwrap(),
        std::fs::read(dir.join("2.png")).unwrap()
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn schematics_render_in_the_paper_colours() {
    let dir = scratch("schematic");
    super::fig01_models(&dir.join("fig01.png"), &dir.join("fig01.svg")).unwrap();
    super::fig08_shear_frame(&dir.join("fig08.png"), &dir.join("fig08.svg")).unwrap();
    let f1 = Image::read(&dir.join("fig01.png"));
    for c in [
        colors::VESICLE,
        colors::CAPSULE,
        colors::VESICLE_CAPSULE,
        colors::CAPSULE_CAPSULE,
    ] {
        assert!(
            f1.count_all(c) > 50,
            "figure 1 shows the model colour {c:?}"
        );
    }
    let f8 = Image::read(&dir.join("fig08.png"));
    assert!(
        f8.count_all(Rgb(0, 0, 0)) > 200,
        "figure 8 has black strokes"
    );
    for name in ["fig01.svg", "fig08.svg"] {
        check_svg(&std::fs::read_to_string(dir.join(name)).unwrap());
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// Writes sample figures to /tmp/rbcflow-plot-samples for looking at them:
/// `cargo test --release --lib plot::tests::samples -- --ignored`.
#[test]
#[ignore]
fn samples() {
    let dir = Path::new("/tmp/rbcflow-plot-samples");
    render(
        &two_panels(),
        &dir.join("two_panels.png"),
        &dir.join("two_panels.svg"),
    )
    .unwrap();
    let section: Vec<(f64, f64)> = (0..=128)
        .map(|i| i as f64 * std::f64::consts::TAU / 128.0)
        .map(|t| (1.3 * t.cos(), 0.45 * t.sin() * (0.3 + t.cos().powi(2))))
        .collect();
    let shape = Panel::new(Axis::linear("x*"), Axis::linear("y*"))
        .letter("(c)")
        .series(Series::line(colors::CAPSULE_CAPSULE, section).label("t* = 0"))
        .legend(true)
        .equal_aspect(true);
    let gap: Vec<(f64, f64)> = (0..=40)
        .map(|i| i as f64 * 0.25)
        .map(|t| {
            (
                t,
                if (4.0..5.0).contains(&t) {
                    f64::NAN
                } else {
                    1.0 - (-t / 3.0).exp()
                },
            )
        })
        .collect();
    let gaps = Panel::new(Axis::linear("t*").range(0.0, 10.0), Axis::linear("D"))
        .letter("(d)")
        .series(Series::line(colors::VESICLE_CAPSULE, gap).label("with a NaN gap"))
        .ref_line(RefLine::horizontal(0.8, colors::GREY).label("D = 0.8"))
        .legend(true);
    let fig = two_panels().panel(shape).panel(gaps);
    let fig = Figure { rows: 2, ..fig };
    render(
        &fig,
        &dir.join("four_panels.png"),
        &dir.join("four_panels.svg"),
    )
    .unwrap();
    super::fig01_models(&dir.join("fig01.png"), &dir.join("fig01.svg")).unwrap();
    super::fig08_shear_frame(&dir.join("fig08.png"), &dir.join("fig08.svg")).unwrap();
}

#[test]
fn open_points_are_rings_around_the_data_point() {
    let dir = scratch("open");
    let (png, svg) = (dir.join("o.png"), dir.join("o.svg"));
    let panel = Panel::new(
        Axis::linear("x").range(0.0, 4.0),
        Axis::linear("y").range(0.0, 4.0),
    )
    .series(Series::new(
        super::Mark::OpenPoints,
        colors::CAPSULE,
        [(2.0, 2.0)],
    ));
    let fig = Figure::single(panel);
    render(&fig, &png, &svg).unwrap();
    let img = Image::read(&png);
    let plan = FigurePlan::new(&fig).unwrap();
    let ((x0, y0), (w, h)) = plan.panels[0].plot;
    let (cx, cy) = (
        (x0 as f64 + 0.5 * (w - 1) as f64).round() as u32,
        (y0 as f64 + 0.5 * (h - 1) as f64).round() as u32,
    );
    let blue = colors::CAPSULE;
    // The ring (radius 6 px, 2 px wide) is drawn around the point, its inside left empty.
    assert!(
        img.count(blue, cx - 9..cx + 10, cy - 9..cy + 10) > 20,
        "a ring"
    );
    // Its centre: the centroid of the ring's pixels (within a pixel of the data point).
    let ring: Vec<(u32, u32)> = (cy - 9..cy + 10)
        .flat_map(|y| (cx - 9..cx + 10).map(move |x| (x, y)))
        .filter(|&(x, y)| img.at(x, y) == blue)
        .collect();
    let n = ring.len() as f64;
    let mx = (ring.iter().map(|p| p.0 as f64).sum::<f64>() / n).round() as u32;
    let my = (ring.iter().map(|p| p.1 as f64).sum::<f64>() / n).round() as u32;
    assert!(
        mx.abs_diff(cx) <= 1 && my.abs_diff(cy) <= 1,
        "centred on the point"
    );
    assert_eq!(
        img.count(blue, mx - 2..mx + 3, my - 2..my + 3),
        0,
        "an empty centre"
    );
    assert_eq!(
        img.count(blue, x0 as u32..cx - 12, y0 as u32..y0 as u32 + h),
        0,
        "nothing else"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// The legend does not hide a reference line's label: with the data along the bottom it
/// goes to the upper right, unless a labelled vertical line near the right edge puts its
/// label there, and then to the upper left.
#[test]
fn the_legend_keeps_clear_of_a_reference_label() {
    use super::plan::Corner;
    let low: Vec<(f64, f64)> = (0..=50).map(|i| (i as f64 / 50.0, 0.05)).collect();
    let panel = Panel::new(
        Axis::linear("x").range(0.0, 1.0),
        Axis::linear("y").range(0.0, 1.0),
    )
    .series(Series::line(colors::CAPSULE, low).label("data"))
    .legend(true);
    let corner =
        |p: &Panel| FigurePlan::new(&Figure::single(p.clone())).unwrap().panels[0].legend_corner;
    assert_eq!(corner(&panel), Corner::UpperRight);
    let labelled = panel
        .clone()
        .ref_line(RefLine::vertical(0.9, colors::GREY).label("reference"));
    assert_eq!(corner(&labelled), Corner::UpperLeft);
    // Unlabelled, the line hides nothing.
    let bare = panel.ref_line(RefLine::vertical(0.9, colors::GREY));
    assert_eq!(corner(&bare), Corner::UpperRight);
}

/// A vertical line's label goes to the place along the line with the fewest data under
/// it, preferring the top, then the bottom, then the middle: to the bottom when points sit
/// at the top beside the line, to the middle when points sit at both ends, at the top
/// otherwise (also for an unlabelled or a horizontal line); the legend keeps clear of it.
#[test]
fn a_vertical_label_goes_where_the_data_are_not() {
    use super::plan::{Corner, LabelPlace};
    let plan = |p: &Panel| {
        let fig = Figure::single(p.clone());
        let plan = FigurePlan::new(&fig).unwrap();
        (
            plan.panels[0].ref_label_places.clone(),
            plan.panels[0].legend_corner,
        )
    };
    let axes = || {
        Panel::new(
            Axis::linear("x").range(0.0, 1.0),
            Axis::linear("y").range(0.0, 1.0),
        )
    };
    let line = || RefLine::vertical(0.9, colors::GREY).label("reference");
    // Points at the top just left of the line: where its label would go.
    let top = vec![(0.85, 0.99), (0.88, 0.98), (0.1, 0.5)];
    let bottom: Vec<(f64, f64)> = top.iter().map(|&(a, b)| (a, 1.0 - b)).collect();
    let crowded_top = axes()
        .series(Series::points(colors::CAPSULE, top.clone()).label("data"))
        .legend(true)
        .ref_line(line());
    let (places, corner) = plan(&crowded_top);
    assert_eq!(places, vec![LabelPlace::Bottom]);
    // The label at the lower right now: the legend goes elsewhere.
    assert_ne!(corner, Corner::LowerRight);
    let crowded_bottom = axes()
        .series(Series::points(colors::CAPSULE, bottom.clone()))
        .ref_line(line());
    assert_eq!(plan(&crowded_bottom).0, vec![LabelPlace::Top]);
    let both = axes()
        .series(Series::points(
            colors::CAPSULE,
            top.iter().chain(&bottom).copied(),
        ))
        .ref_line(line());
    assert_eq!(plan(&both).0, vec![LabelPlace::Middle]);
    // An unlabelled line and a horizontal one: nothing to move.
    let bare = axes()
        .series(Series::points(colors::CAPSULE, top))
        .ref_line(RefLine::vertical(0.9, colors::GREY))
        .ref_line(RefLine::horizontal(0.5, colors::GREY).label("h"));
    assert_eq!(plan(&bare).0, vec![LabelPlace::Top, LabelPlace::Top]);
    // Drawn in each place without error, on a log axis too.
    let dir = std::env::temp_dir().join(format!("rbcflow-plot-label-place-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = Panel::new(
        Axis::log("x").range(0.1, 10.0),
        Axis::log("y").range(1e-3, 1.0),
    )
    .series(Series::points(colors::CAPSULE, [(5.0, 0.9), (5.0, 1.1e-3)]))
    .ref_line(RefLine::vertical(8.0, colors::GREY).label("reference"));
    assert_eq!(plan(&log).0, vec![LabelPlace::Middle]);
    for (name, p) in [
        ("bottom", &crowded_top),
        ("top", &crowded_bottom),
        ("middle", &both),
        ("log", &log),
    ] {
        let (png, svg) = (
            dir.join(format!("{name}.png")),
            dir.join(format!("{name}.svg")),
        );
        render::render(&Figure::single(p.clone()), &png, &svg).unwrap();
        assert!(std::fs::read_to_string(&svg).unwrap().contains("reference"));
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The three line styles along a horizontal line: solid covers it, dashed about 60 % of
/// it (9 px on, 6 off), dotted about a third (2 on, 4 off), each in its own colour only.
#[test]
fn solid_dashed_and_dotted_lines_cover_their_share_of_a_line() {
    let dir = scratch("line-styles");
    let cover = |mark: super::Mark| {
        let (png, svg) = (dir.join("l.png"), dir.join("l.svg"));
        let panel = Panel::new(
            Axis::linear("x").range(0.0, 4.0),
            Axis::linear("y").range(0.0, 4.0),
        )
        .series(Series::new(mark, colors::CAPSULE, [(0.5, 2.0), (3.5, 2.0)]));
        let fig = Figure::single(panel);
        render(&fig, &png, &svg).unwrap();
        let img = Image::read(&png);
        let plan = FigurePlan::new(&fig).unwrap();
        let ((x0, y0), (w, h)) = plan.panels[0].plot;
        let cy = (y0 as f64 + 0.5 * (h - 1) as f64).round() as u32;
        // The columns of the line's middle half, each counted once if any of its pixels
        // within 2 px of the line is blue.
        let (a, b) = (x0 as u32 + 3 * w / 8, x0 as u32 + 5 * w / 8);
        let on = (a..b)
            .filter(|&x| img.count(colors::CAPSULE, x..x + 1, cy - 2..cy + 3) > 0)
            .count();
        on as f64 / (b - a) as f64
    };
    let (solid, dashed, dotted) = (
        cover(super::Mark::Line),
        cover(super::Mark::Dashed),
        cover(super::Mark::Dotted),
    );
    assert!(solid > 0.99, "solid covers {solid}");
    assert!((0.5..0.75).contains(&dashed), "dashed covers {dashed}");
    assert!((0.25..0.5).contains(&dotted), "dotted covers {dotted}");
}
