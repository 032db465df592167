//! The HTML report and the plot exports: the demo car's report holds every section and figure,
//! each figure's SVG holds one path per series of the library's figure, its numbers are the
//! library's results, exports parse, a zoomed CSV holds only the visible range, and the report
//! renders in a headless browser (Chromium, skipped with a reason where not installed).

use std::path::{Path, PathBuf};
use std::process::Command;

use steertune::analysis::tune;
use steertune::data::{self, LoadReport, Recording};
use steertune::metrics;
use steertune::model::P;
use steertune::plot::figures::{self, RunTrace};
use steertune::plot::svg::{self, SvgOptions};
use steertune::preset::Preset;
use steertune::report::{self, html, ReportOptions};
use steertune::sim::{self, ReplayInput, SimConfig};

fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo")
}

fn car_files(car: &str) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for run in ["run1", "run2"] {
        let mut f: Vec<PathBuf> = std::fs::read_dir(demo().join(car).join(run))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .collect();
        f.sort();
        v.extend(f);
    }
    v
}

fn load(car: &str) -> Vec<LoadReport> {
    car_files(car).iter().map(|p| data::read_recording(p).unwrap()).collect()
}

fn preset(car: &str) -> Preset {
    Preset::load(&demo().join("cars").join(format!("{car}.json"))).unwrap().0
}

const CARS: [&str; 5] = ["demo-hatch-1330", "demo-small-970", "demo-suv-1374", "demo-crossover-1730", "demo-sedan-1405"];

/// The `data-value` of the cell with `data-key` = key.
fn value(doc: &roxmltree::Document, key: &str) -> f64 {
    let n = doc.descendants().find(|n| n.attribute("data-key") == Some(key)).unwrap_or_else(|| panic!("no cell {key}"));
    n.attribute("data-value").unwrap().parse().unwrap()
}

fn series_paths(svg: roxmltree::Node) -> usize {
    svg.descendants().filter(|n| n.has_tag_name("path") && n.attribute("class") == Some("series")).count()
}

#[test]
fn the_demo_cars_report_holds_every_section_and_figure_and_the_librarys_numbers() {
    let car = "demo-hatch-1330";
    let pr = preset(car);
    let r = report::build(&pr, &pr.params, load(car), Vec::new(), &ReportOptions::default()).unwrap();
    let text = html::render(&r);
    assert!(text.len() < 3 << 20, "the report is {} bytes", text.len());
    // Self-contained: nothing fetched from elsewhere.
    for bad in ["<script", "<img", "<link", "@import", "url(http", "src=\""] {
        assert!(!text.contains(bad), "the report contains {bad}");
    }
    // Well-formed (parsed as XML: every element closed, every entity valid).
    let doc = roxmltree::Document::parse_with_options(&text, roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() }).unwrap();
    for id in [
        "section-car",
        "section-recordings",
        "section-figures",
        "section-rms",
        "parameters",
        "derived",
        "recordings",
        "rms-metrics",
        "rms-time",
    ] {
        assert!(doc.descendants().any(|n| n.attribute("id") == Some(id)), "missing #{id}");
    }
    // The six figure kinds, each one inline SVG with one path per series of the library's figure.
    let figs: Vec<roxmltree::Node> = doc.descendants().filter(|n| n.attribute("class") == Some("figure")).collect();
    let kinds: Vec<&str> = figs.iter().map(|f| f.attribute("data-kind").unwrap()).collect();
    assert_eq!(kinds, ["time-series", "residuals", "loops", "metrics-vs-speed", "assist-map", "course"]);
    for (node, (kind, fig)) in figs.iter().zip(&r.figures) {
        let svgs: Vec<roxmltree::Node> = node.children().filter(|c| c.has_tag_name("svg")).collect();
        assert_eq!(svgs.len(), 1, "{kind}");
        let expected: usize = fig.panels.iter().map(|a| a.series.len()).sum();
        assert!(expected >= 2, "{kind} has {expected} series");
        assert_eq!(series_paths(svgs[0]), expected, "{kind}");
        assert_eq!(svgs[0].descendants().filter(|n| n.attribute("class") == Some("axes")).count(), fig.panels.len(), "{kind}");
        // Axis labels with units on every panel.
        for a in &fig.panels {
            let labels: Vec<&str> = svgs[0].descendants().filter_map(|n| n.text()).collect();
            assert!(labels.contains(&a.y.label().as_str()), "{kind}: y label {}", a.y.label());
        }
    }
    // The time series shows the recorded and simulated signals of the run the report picked
    // (shortest cone distance, fastest run).
    let shown = &r.recordings[r.shown].rec;
    assert_eq!(shown.cone_distance_m(), Some(35.0));
    assert!(r.figures[0].1.panels[0].series.iter().any(|s| s.name == "simulated"));

    // Numbers equal the library's, computed here independently of the report.
    let recs: Vec<Recording> = load(car).into_iter().map(|l| l.recording).collect();
    let (runs, _) = tune::car_runs(&recs).unwrap();
    let cmp = tune::compare(&pr.params, &runs, &SimConfig::default()).unwrap();
    assert_eq!(value(&doc, "rms.steering_sensitivity"), cmp.rms.steering_sensitivity);
    assert_eq!(value(&doc, "rms.lat_acc_range"), cmp.rms.lat_acc_range);
    for (b, v) in &cmp.rms.torque_gradient {
        assert_eq!(value(&doc, &format!("rms.torque_gradient_b{b}")), *v);
    }
    for (i, rec) in recs.iter().enumerate() {
        let m = metrics::of_recording(rec).unwrap();
        assert_eq!(value(&doc, &format!("rec{i}.steering_sensitivity")), m.steering_sensitivity_g_per_100deg);
        assert_eq!(value(&doc, &format!("rec{i}.torque_gradient")), m.torque_gradient_nm_per_g.unwrap());
        assert_eq!(value(&doc, &format!("rec{i}.mean_speed_kmh")), m.mean_speed_kmh);
    }
    assert_eq!(value(&doc, "param.mass"), pr.params[P::Mass]);
    assert_eq!(value(&doc, "cornering_stiffness_front"), steertune::model::tyre::cornering_stiffness(&pr.params).0);
    // Time-domain RMS of the replay residual: recomputed from a replay here.
    let model = steertune::model::Model::new(&pr.params).unwrap();
    let rec = &recs[0];
    let run = sim::replay(&model, &ReplayInput::from_recording(rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap()).unwrap();
    let ay: Vec<f64> = rec.lat_acc_mps2.as_ref().unwrap().iter().zip(&run.lat_acc).map(|(a, b)| (a - b) / steertune::model::G).collect();
    let rms = (ay.iter().map(|x| x * x).sum::<f64>() / ay.len() as f64).sqrt();
    assert!((value(&doc, "res0.ay") - rms).abs() <= 1e-12 * rms.max(1.0));
}

#[test]
fn five_cars_side_by_side_in_a_report_and_a_figure() {
    let pr = preset(CARS[0]);
    let others: Vec<(String, Vec<LoadReport>)> = CARS[1..].iter().map(|c| (c.to_string(), load(c))).collect();
    let r = report::build(&pr, &pr.params, load(CARS[0]), others, &ReportOptions::default()).unwrap();
    assert_eq!(r.compare.len(), 5);
    let text = html::render(&r);
    let doc = roxmltree::Document::parse_with_options(&text, roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() }).unwrap();
    let fig = doc.descendants().find(|n| n.attribute("data-kind") == Some("compare")).expect("the side-by-side figure");
    // Per car and cone distance: its runs (markers) and its fit, in each of the three panels;
    // plus the model's curve per cone distance.
    let (_, f) = r.figures.iter().find(|(k, _)| *k == "compare").unwrap();
    for a in &f.panels {
        for car in CARS {
            for b in [35, 55] {
                assert!(a.series.iter().any(|s| s.name == format!("recorded, {car}, b = {b} m")), "{}: {car} b {b}", a.title);
                assert!(a.series.iter().any(|s| s.name == format!("fit of recorded, {car}, b = {b} m")), "{}: fit {car} b {b}", a.title);
            }
        }
        // One colour per car.
        let mut colours: Vec<[u8; 3]> = a.series.iter().filter(|s| s.name.starts_with("recorded")).map(|s| s.colour).collect();
        colours.sort();
        colours.dedup();
        assert_eq!(colours.len(), 5);
    }
    assert_eq!(
        series_paths(fig.children().find(|c| c.has_tag_name("svg")).unwrap()),
        f.panels.iter().map(|a| a.series.len()).sum::<usize>()
    );
    // The table: every car at every common speed of each cone distance, read from its own fits.
    assert!(doc.descendants().any(|n| n.attribute("id") == Some("compare")));
    assert!(!r.compare_table.is_empty());
    for (i, row) in r.compare_table.iter().enumerate() {
        let car = r.compare.iter().find(|c| c.car == row.car).unwrap();
        let k = car.fits.steering_sensitivity[&row.cone_distance_m].as_ref().unwrap();
        let ss = steertune::signal::robust::poly_eval(k, row.speed_kmh);
        assert_eq!(value(&doc, &format!("cmp.{i}.ss")), ss);
    }
    // The demo cars were all driven at about 25 and 50 km/h: both speeds are common.
    for b in [35, 55] {
        let speeds: Vec<f64> = r.compare_table.iter().filter(|x| x.cone_distance_m == b && x.car == CARS[0]).map(|x| x.speed_kmh).collect();
        assert_eq!(speeds.first(), Some(&25.0), "b {b}: {speeds:?}");
        assert_eq!(speeds.last(), Some(&50.0), "b {b}: {speeds:?}");
    }
}

#[test]
fn an_svg_export_parses_and_holds_one_path_per_series() {
    // The paper's nominal assist map: one curve (current = preset) and the four threshold lines
    // (±Tmin, ±Tmax) as one path.
    let pr = Preset::resolve("paper-nominal").unwrap().0;
    let fig = figures::assist_map(&pr.params, Some(("preset", &pr.params)));
    let text = svg::render(&fig, &SvgOptions::default());
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(series_paths(root), 2);
    let vlines = root.descendants().find(|n| n.attribute("class") == Some("series") && n.attribute("data-series") == Some("")).unwrap();
    assert_eq!(vlines.attribute("d").unwrap().matches('M').count(), 4);
    // With changed parameters the preset's curve is drawn too.
    let mut p = pr.params;
    p[P::AssistGain] *= 1.2;
    let text = svg::render(&figures::assist_map(&p, Some(("preset", &pr.params))), &SvgOptions::default());
    assert_eq!(series_paths(roxmltree::Document::parse(&text).unwrap().root_element()), 3);
}

#[test]
fn a_csv_export_of_a_zoomed_time_series_holds_only_the_visible_range() {
    let rec = data::read_recording(&car_files("demo-hatch-1330")[1]).unwrap().recording;
    let pr = preset("demo-hatch-1330");
    let model = steertune::model::Model::new(&pr.params).unwrap();
    let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap();
    let run = sim::replay(&model, &input).unwrap();
    let fig = figures::time_series(&RunTrace { rec: &rec, replay: Some(&run), input: Some(&input), residual: None });
    let ay = &fig.panels[0];
    let (t0, t1) = (2.0, 3.5);
    let csv = ay.visible_csv(t0, t1, f64::NEG_INFINITY, f64::INFINITY);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, ["time (s)", "recorded: ay (g)", "simulated: ay (g)"]);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    let inside = rec.time_s.iter().filter(|&&t| (t0..=t1).contains(&t)).count();
    assert_eq!(rows.len(), inside);
    for r in &rows {
        assert!((t0..=t1).contains(&r[0]));
        let i = rec.time_s.iter().position(|&t| t == r[0]).unwrap();
        assert_eq!(r[1], rec.lat_acc_mps2.as_ref().unwrap()[i] / steertune::model::G);
        assert_eq!(r[2], run.lat_acc[i] / steertune::model::G);
    }
    // Zoomed in y as well: values outside are blank cells, the rows (time) stay.
    let csv = ay.visible_csv(t0, t1, 0.0, f64::INFINITY);
    let blank = csv.lines().skip(1).filter(|l| l.split(',').nth(1) == Some("")).count();
    let negative = rec.time_s.iter().zip(rec.lat_acc_mps2.as_ref().unwrap()).filter(|(t, a)| (t0..=t1).contains(*t) && **a < 0.0).count();
    assert_eq!(blank, negative);
}

fn steertune_cli(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).output().expect("run steertune");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn steertune_plot_writes_svg_csv_and_png_and_refuses_unknown_views() {
    let dir = tempfile::tempdir().unwrap();
    let car = demo().join("demo-hatch-1330").display().to_string();
    let preset = demo().join("cars/demo-hatch-1330.json").display().to_string();
    for view in ["time-series", "loops", "metrics-vs-speed", "assist-map", "course"] {
        let out = dir.path().join(format!("{view}.svg"));
        let (code, _, err) = steertune_cli(&["plot", "--view", view, "--preset", &preset, &car, "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{view}: {err}");
        let text = std::fs::read_to_string(&out).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        assert!(series_paths(doc.root_element()) >= 2, "{view}");
    }
    let csv = dir.path().join("loops.csv");
    let (code, _, err) = steertune_cli(&["plot", "--view", "loops", "--preset", &preset, &car, "--out", csv.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("# steering wheel angle vs lateral acceleration\n"), "{}", &text[..80.min(text.len())]);
    assert!(text.contains("recorded: angle (deg)"));
    let png = dir.path().join("assist.png");
    let (code, _, err) = steertune_cli(&["plot", "--view", "assist-map", "--preset", &preset, "--out", png.to_str().unwrap()]);
    if cfg!(feature = "png") {
        assert_eq!(code, 0, "{err}");
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // 2x the SVG's 900 px width: the IHDR width field.
        assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 1800);
    } else {
        assert_eq!(code, 1);
        assert!(err.contains("feature `png`"), "{err}");
    }
    let (code, _, err) = steertune_cli(&["plot", "--view", "nyquist", "--preset", &preset, &car, "--out", "x.svg"]);
    assert_eq!(code, 1);
    assert!(err.contains("--view nyquist: unknown view (known: time-series, loops"), "{err}");
    let (code, _, err) = steertune_cli(&["plot", "--view", "loops", "--preset", &preset, &car, "--out", "x.pdf"]);
    assert_eq!(code, 1);
    assert!(err.contains("x.pdf: the file must end in .svg, .png or .csv"), "{err}");
}

/// Every figure of the report is rendered, in every environment: by resvg (the rasteriser the PNG
/// export uses) always, each figure drawing something and not a blank or black square; and by
/// Chromium as well where it is installed (its DOM and a PDF print).
#[test]
fn the_report_renders_every_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hatch.html");
    let car = demo().join("demo-hatch-1330").display().to_string();
    let preset = demo().join("cars/demo-hatch-1330.json").display().to_string();
    let (code, stdout, err) = steertune_cli(&["report", "--preset", &preset, &car, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("8 recording(s) of demo-hatch-1330, 6 figure(s)"), "{stdout}");
    #[cfg(feature = "png")]
    {
        let html = std::fs::read_to_string(&out).unwrap();
        let svgs: Vec<&str> = html.match_indices("<svg").map(|(i, _)| &html[i..i + html[i..].find("</svg>").unwrap() + 6]).collect();
        assert_eq!(svgs.len(), 6);
        for (k, svg) in svgs.iter().enumerate() {
            // The series draw in colour: a figure without its data has no coloured pixel.
            eprintln!("figure {k}: {:.4}", steertune::plot::png::coloured_fraction(svg).unwrap());
            let ink = steertune::plot::png::coloured_fraction(svg).unwrap();
            assert!((0.002..0.5).contains(&ink), "figure {k}: {ink:.4} of its pixels in colour");
        }
    }
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| Path::new(p).exists());
    let Some(chromium) = chromium else {
        println!("no Chromium at /usr/bin/chromium: the figures were rendered by resvg only");
        return;
    };
    let url = format!("file://{}", out.display());
    let run = |extra: &[&str]| {
        let o = Command::new(chromium)
            .args(["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions"])
            .arg(format!("--user-data-dir={}", dir.path().join("profile").display()))
            .args(extra)
            .arg(&url)
            .output()
            .unwrap();
        (o.status.success(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    // The DOM the browser built: every figure's SVG is there as an element, not as text.
    let (ok, dom, err) = run(&["--dump-dom"]);
    assert!(ok, "{err}");
    assert_eq!(dom.matches("<svg").count(), 6, "{}", &dom[..400.min(dom.len())]);
    assert!(dom.contains(r#"id="section-rms""#));
    // Printing to PDF works (what a reviewer does with it).
    let pdf = dir.path().join("hatch.pdf");
    let (ok, _, err) = run(&[&format!("--print-to-pdf={}", pdf.display()), "--no-pdf-header-footer"]);
    assert!(ok, "{err}");
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF") && bytes.len() > 20_000, "{} bytes", bytes.len());
}

/// The report of a measured drive says what the flow did (issue 31): `report LOG --fit` on the
/// RAV4 minute has the fit's section with training and validation errors of every signal the car
/// logged (the yaw rate among them), the fitted parameters with intervals and the held ones with
/// why; the time series plots the yaw rate; no metric it cannot give prints as 0.0000.
#[test]
fn the_report_of_a_measured_drive_has_the_fit_and_the_yaw_rate() {
    let dir = tempfile::tempdir().unwrap();
    let rav4 = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017");
    let out = dir.path().join("rav4.html");
    let (code, stdout, err) = steertune_cli(&[
        "report",
        rav4.join("rav4_2018-08-02_seg40.log").to_str().unwrap(),
        "--preset",
        "rav4-2017-datasheet",
        "--fit",
        "--holdout-pct",
        "50",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("1 recording(s)"), "{stdout}");
    let html = std::fs::read_to_string(&out).unwrap();
    let doc_text = html.clone();
    assert!(doc_text.contains(r#"id="section-fit""#) && doc_text.contains(r#"id="fit-rms""#));
    let fit = &doc_text[doc_text.find(r#"id="fit-rms""#).unwrap()..];
    let fit = &fit[..fit.find("</table>").unwrap()];
    for row in ["lateral acceleration", "yaw rate"] {
        let cells = &fit[fit.find(row).unwrap_or_else(|| panic!("{row} row: {fit}"))..];
        let cells = &cells[..cells.find("</tr>").unwrap()];
        assert!(!cells.contains("not measured"), "{row} has both errors: {cells}");
    }
    // The validation of the README's RAV4 figures: the second half within openpilot's model's error.
    let yaw = &fit[fit.find("yaw rate").unwrap()..];
    let values: Vec<f64> = yaw.split("<td>").skip(1).take(2).map(|c| c.split('<').next().unwrap().trim().parse().unwrap()).collect();
    assert!(values[1] > 0.0 && values[1] < 0.2, "yaw rate validation RMS {values:?}");
    assert!(doc_text.contains(r#"id="fit-held""#) && doc_text.contains("held at the data-sheet value"));
    assert!(doc_text.contains("yaw rate (deg/s)") || doc_text.contains(">yaw rate<"), "the time series plots the yaw rate");
    // No metric the data cannot give prints as 0.0000: the paper's metrics are a dash with why.
    let rms = &doc_text[doc_text.find(r#"id="section-rms""#).unwrap()..];
    let rms = &rms[..rms.find("</section>").unwrap()];
    assert!(rms.contains("— no run of this car is a double lane change"), "{rms}");
    assert!(!rms.contains("rms.steering_sensitivity"), "{rms}");
}
