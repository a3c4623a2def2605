//! The campaign report: its numbers against statistics recomputed independently from the
//! Parquet parts (pyarrow and plain Python), its Markdown tables well-formed, every figure
//! present as a valid SVG file and inline in report.html, `compare`, and report.html
//! rendered by headless Chromium.

mod common;

use ascentmc::campaign::run;
use ascentmc::report::document::check_markdown_tables;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The baseline's dispersions at 2 000 runs (enough to demonstrate 99.865% / 90%: 1 705) with 50 recorded histories and the optional
/// requirements on, one campaign shared by the tests of this file.
fn campaign() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::tmp_dir("report", "baseline");
        let text = std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("dispersions/baseline.toml"),
        )
        .unwrap()
        .replace("runs = 10000", "runs = 2000")
        .replace("chunk = 1000", "chunk = 500")
        .replace("backend = \"auto\"", "backend = \"cpu\"");
        let text = format!(
            "{text}\n[report]\nhistories = 50\nm_f_min_kg = 146000.0\nmax_qbar_alpha_pa_deg = \
                120000.0\n"
        );
        let spec = dir.join("spec.toml");
        std::fs::write(&spec, text).unwrap();
        let out = dir.join("out");
        let o = run(&spec, &common::campaign_options(&out)).unwrap();
        assert!(o.complete);
        out
    })
}

fn python(script: &str) -> Option<String> {
    let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let o = std::process::Command::new(&py)
        .arg("-c")
        .arg(script)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {py}: {e}"));
    if o.status.success() {
        return Some(String::from_utf8_lossy(&o.stdout).to_string());
    }
    let err = String::from_utf8_lossy(&o.stderr);
    if err.contains("No module named 'pyarrow'")
        && std::env::var("ASCENTMC_REQUIRE_PYARROW").as_deref() != Ok("1")
    {
        println!("SKIPPED: pyarrow not installed (set ASCENTMC_REQUIRE_PYARROW=1 to fail instead)");
        return None;
    }
    panic!("python check failed:\n{err}");
}

/// The statistics recomputed in Python from the parts alone, compared with summary.json:
/// moments, the type-7 quantile, success, the order-statistic verdict (binomial from
/// math.lgamma), the worst run and Spearman's rho of the top driver.
const RECOMPUTE: &str = r#"
import json, math, sys
import pyarrow.dataset as ds
out = sys.argv[1]
t = ds.dataset(out + '/runs', format='parquet').to_table().to_pydict()
s = json.load(open(out + '/summary.json'))
n = len(t['run_id'])
ok = [i for i in range(n) if t['status'][i] == 'ok']
def close(name, a, b, rel=1e-9):
    if not (abs(a - b) <= rel * max(1.0, abs(a), abs(b))):
        raise SystemExit(f'{name}: python {a!r} vs report {b!r}')
assert isinstance(t['success'][0], bool), 'success is boolean'
assert set(t['backend']) == {'cpu'} and set(t['adapter']) == {'rayon'}
assert set(t['campaign']) == {'baseline'}
assert s['campaign'] == 'baseline' and s['backend'] == 'cpu' and s['seed'] == '20261213'
assert min(t['cd_scale']) > 0.5 and abs(sum(t['cd_scale']) / n - 1) < 0.01, 'scales are factors'
close('runs', n, s['runs'])
close('successes', sum(t['success']), s['successes'])
def quantile(v, p):
    v = sorted(v); h = (len(v) - 1) * p; i = math.floor(h); j = min(i + 1, len(v) - 1)
    return v[i] + (h - i) * (v[j] - v[i])
for c in ['perigee_km', 'm_f_kg', 'e', 'max_qbar_alpha_pa_deg', 'v_f_mps']:
    v = [t[c][i] for i in ok]
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))
    close(c + '.mean', m, s[c + '.mean'])
    close(c + '.sigma', sd, s[c + '.sigma'], 1e-7)
    close(c + '.p99_865', quantile(v, 0.99865), s[c + '.p99_865'])
    close(c + '.p0_135', quantile(v, 0.00135), s[c + '.p0_135'])
# The order-statistic verdict on the perigee miss (99.865% / 90%).
def cdf(k, n, q):
    return sum(math.exp(math.lgamma(n + 1) - math.lgamma(j + 1) - math.lgamma(n - j + 1) + j * math.log(q) + (n - j) * math.log1p(-q)) for j in range(k + 1))
allowed = -1
while cdf(allowed + 1, n, 0.00135) <= 0.1:
    allowed += 1
assert s['verdict.perigee_miss.allowed_failures'] == (allowed if allowed >= 0 else None), (allowed, s['verdict.perigee_miss.allowed_failures'])
miss = sorted(abs(t['perigee_km'][i] - 148.164) if t['status'][i] == 'ok' else float('inf') for i in range(n))
assert allowed >= 0, '2000 runs demonstrate 99.865% / 90% with no failure'
close('perigee bound', miss[n - (allowed + 1)], s['verdict.perigee_miss.bound'])
close('perigee margin', 2.0 - miss[n - (allowed + 1)], s['verdict.perigee_miss.margin'])
fails = sum(1 for x in miss if not x <= 2.0)
assert s['verdict.perigee_miss.met'] == (fails <= allowed), 'verdict'
mf_fail = sum(1 for i in range(n) if not (t['status'][i] == 'ok' and t['m_f_kg'][i] >= 146000.0))
assert s['verdict.propellant_reserve.failures'] == mf_fail, (mf_fail, s['verdict.propellant_reserve.failures'])
w = max(ok, key=lambda i: abs(t['perigee_km'][i] - 148.164))
assert s['perigee_km.worst_run'] == t['run_id'][w]
def ranks(v):
    o = sorted(range(len(v)), key=lambda i: v[i]); r = [0.0] * len(v); i = 0
    while i < len(o):
        j = i
        while j + 1 < len(o) and v[o[j + 1]] == v[o[i]]: j += 1
        for k in range(i, j + 1): r[o[k]] = (i + j) / 2 + 1
        i = j + 1
    return r
def spearman(x, y):
    rx, ry = ranks(x), ranks(y); mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    return sxy / math.sqrt(sum((a - mx) ** 2 for a in rx) * sum((b - my) ** 2 for b in ry))
y = [t['m_f_kg'][i] for i in ok]
x = [t['exhaust_velocity_scale'][i] for i in ok]
close('rho(m_f, Isp)', spearman(x, y), s['drivers.m_f_kg.exhaust_velocity_scale.spearman'], 1e-9)
print(f"recomputed from {n} runs: perigee mean {s['perigee_km.mean']:.5f} km, rho(m_f, Isp) {s['drivers.m_f_kg.exhaust_velocity_scale.spearman']:+.3f}, perigee margin {s['verdict.perigee_miss.margin']:.4f} km")
"#;

#[test]
fn the_reports_numbers_match_statistics_recomputed_from_the_parquet() {
    let out = campaign();
    let script = format!(
        "import sys\nsys.argv = ['x', {:?}]\n{RECOMPUTE}",
        out.display().to_string()
    );
    if let Some(s) = python(&script) {
        println!("{}", s.trim());
    }
}

fn figures_of(md: &str) -> Vec<String> {
    md.lines()
        .filter_map(|l| {
            let r = l.strip_prefix("![")?;
            let (_, rest) = r.split_once("](")?;
            Some(rest.trim_end_matches(')').to_string())
        })
        .collect()
}

#[test]
fn markdown_tables_are_well_formed_and_every_figure_is_there() {
    let out = campaign();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let tables = check_markdown_tables(&md).unwrap();
    let figs = figures_of(&md);
    println!("report.md: {tables} tables, {} figures", figs.len());
    for section in [
        "## Verdict",
        "## Orbit",
        "## Insertion state at cutoff",
        "## Propellant",
        "## Control and loads",
        "## Drivers",
        "## Dispersed time histories",
        "## Inputs",
    ] {
        assert!(md.contains(section), "no {section}");
    }
    // Every headline output has its drivers over all 14 inputs, and envelopes were drawn.
    for f in [
        "drivers_perigee_km.svg",
        "drivers_m_f_kg.svg",
        "drivers_max_qbar_alpha_pa_deg.svg",
        "envelope_qbar_alpha_pa_deg.svg",
        "envelope_h_km.svg",
        "insertion_v_gamma.svg",
    ] {
        assert!(figs.iter().any(|x| x == f), "no figure {f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<figure").count(), figs.len());
    assert!(
        !html.contains("http://")
            || html.matches("http://").count()
                == html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count(),
        "no network references"
    );
    // Every figure a file of well-formed XML (Python's strict parser).
    let list: Vec<String> = figs
        .iter()
        .map(|f| out.join(f).display().to_string())
        .collect();
    for f in &list {
        assert!(Path::new(f).exists(), "{f} missing");
    }
    let script = format!(
        "import xml.etree.ElementTree as ET\nfor f in {list:?}:\n    r = ET.parse(f).getroot()\n    \
         assert r.tag.endswith('svg'), f\nprint(len({list:?}), 'SVG files parse')\n"
    );
    let o = std::process::Command::new("python3")
        .arg("-c")
        .arg(&script)
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The eps sweep's header has pipes in it: they are escaped.
    let mut d = ascentmc::report::document::Document::default();
    d.table(
        &["mean |alpha(ts)| deg", "x"],
        vec![vec!["1".into(), "2".into()]],
    );
    assert_eq!(check_markdown_tables(&d.markdown()), Ok(1));
}

#[test]
fn compare_sets_two_campaigns_side_by_side() {
    let a = campaign();
    let out = common::tmp_dir("report", "compare");
    let d = ascentmc::campaign::analysis::compare::compare(a, a, &out, false).unwrap();
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    check_markdown_tables(&md).unwrap();
    assert!(out.join("compare.html").exists() && out.join("compare_cdf_m_f_kg.svg").exists());
    // A campaign against itself: every mean difference is zero, the manifests agree.
    assert!(md.contains("B - A = +0.00 points"), "{md}");
    assert!(md.contains("The two manifests agree on every key") && !d.blocks.is_empty());
    // A folder that is not a campaign is refused with a reason.
    let e = ascentmc::campaign::analysis::compare::compare(&out, a, &out, false).unwrap_err();
    assert!(e.contains("not a campaign"), "{e}");
    // Against a campaign of another spec, not finished: refused with advice that matches the
    // command's flags, then compared with --partial, the differing keys shown.
    let dir = common::tmp_dir("report", "compare-b");
    let text = std::fs::read_to_string(a.join("spec.toml"))
        .unwrap()
        .replace(
            "cd_scale = { dist = \"normal\", sigma = 0.05 }",
            "cd_scale = { dist = \"normal\", sigma = 0.10 }",
        )
        .replace("runs = 2000", "runs = 1000");
    assert!(
        text.contains("sigma = 0.10"),
        "the baseline disperses cd_scale"
    );
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text).unwrap();
    let b = dir.join("out");
    run(
        &spec,
        &ascentmc::campaign::CampaignOptions {
            max_chunks: Some(1),
            ..common::campaign_options(&b)
        },
    )
    .unwrap();
    let cmp = |extra: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_ascentmc"))
            .args(["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--out"])
            .arg(dir.join("cmp"))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let (code, err) = cmp(&[]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("pass --partial to use the runs that are there"),
        "{err}"
    );
    let (code, err) = cmp(&["--partial"]);
    assert_eq!(code, Some(0), "{err}");
    let md = std::fs::read_to_string(dir.join("cmp/compare.md")).unwrap();
    check_markdown_tables(&md).unwrap();
    assert!(md.contains("**Partial: B has 500 of 1000 runs**"), "{md}");
    assert!(
        md.lines()
            .any(|l| l.contains("cd_scale") && l.contains("sigma") && l.contains("| 0.05 | 0.1 |")),
        "the spec's difference shown: {md}"
    );
    // Each quantity by its scale: eccentricity (spread ~1e-5) with its digits, not +0.000000;
    // the differences with their units.
    let e_row = md
        .lines()
        .find(|l| l.starts_with("| eccentricity"))
        .unwrap_or_else(|| panic!("no eccentricity row: {md}"));
    assert!(!e_row.contains("+0.000000 ["), "{e_row}");
    assert!(
        md.lines()
            .any(|l| l.starts_with("| perigee") && l.contains("] km |")),
        "{md}"
    );
}

/// Chromium's binary, if installed.
fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|b| {
            let o = std::process::Command::new("which").arg(b).output().ok()?;
            o.status
                .success()
                .then(|| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
        })
}

/// Run chromium with its output in files (its helper processes may keep pipes open after it
/// exits) and a watchdog: a first launch on a loaded machine has been seen to hang in its
/// profile set-up, so a run past 120 s is killed and tried once more with a fresh profile.
fn run_with_watchdog(
    mut c: std::process::Command,
    profile: &std::path::Path,
) -> std::process::Output {
    for attempt in 0..2 {
        let (out_f, err_f) = (profile.with_extension("out"), profile.with_extension("err"));
        c.stdout(std::fs::File::create(&out_f).unwrap());
        c.stderr(std::fs::File::create(&err_f).unwrap());
        let mut child = c.spawn().expect("run chromium");
        let t = std::time::Instant::now();
        let status = loop {
            if let Some(st) = child.try_wait().expect("wait for chromium") {
                break Some(st);
            }
            if t.elapsed() > std::time::Duration::from_secs(120) {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        };
        if let Some(status) = status {
            return std::process::Output {
                status,
                stdout: std::fs::read(&out_f).unwrap_or_default(),
                stderr: std::fs::read(&err_f).unwrap_or_default(),
            };
        }
        println!(
            "chromium hung (attempt {}), killed; trying again",
            attempt + 1
        );
        let _ = std::fs::remove_dir_all(profile);
    }
    panic!("chromium hung twice (120 s each)");
}

#[test]
fn report_html_renders_in_headless_chromium() {
    let Some(chrome) = chromium() else {
        assert!(
            std::env::var("ASCENTMC_REQUIRE_CHROMIUM").as_deref() != Ok("1"),
            "ASCENTMC_REQUIRE_CHROMIUM=1 but no chromium"
        );
        println!(
            "SKIPPED: chromium not installed (set ASCENTMC_REQUIRE_CHROMIUM=1 to fail instead)"
        );
        return;
    };
    // A campaign's report and an epsilon study's, each with every figure it has.
    render(&chrome, campaign(), "campaign");
    render(&chrome, &study(), "study");
}

/// An epsilon study of the paper's vehicle, 5 points of 20 runs (its report.html).
fn study() -> PathBuf {
    let dir = common::tmp_dir("report", "study");
    let spec = dir.join("spec.toml");
    std::fs::write(
        &spec,
        "name = \"study\"\nruns = 20\nchunk = 20\nbackend = \"cpu\"\nalpha_constraint = true\n\
        [study]\nepsilon = { from = 0.3, to = 3.0, points = 5 }\n\
        [dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n",
    )
    .unwrap();
    let out = dir.join("out");
    assert!(
        run(&spec, &common::campaign_options(&out))
            .unwrap()
            .complete
    );
    out
}

/// The report.html of `out` rendered by headless Chromium: no console message, a screenshot,
/// and every figure of its report.md in the DOM as an SVG.
fn render(chrome: &Path, out: &Path, what: &str) {
    let page = format!("file://{}", out.join("report.html").display());
    let png = out.join("report.png");
    let profile = common::tmp_dir("report", &format!("chromium-profile-{what}"));
    let base = |extra: &[&str]| {
        let mut c = std::process::Command::new(chrome);
        c.args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            &format!("--user-data-dir={}", profile.display()),
        ]);
        c.args(extra);
        c.arg(&page);
        run_with_watchdog(c, &profile)
    };
    let shot = base(&[
        "--window-size=1200,2400",
        &format!("--screenshot={}", png.display()),
    ]);
    let err = String::from_utf8_lossy(&shot.stderr);
    let console: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    let size = std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0);
    assert!(
        shot.status.success() && size > 20_000,
        "no screenshot ({size} bytes): {err}"
    );
    // The rendered page holds every figure as an SVG element.
    let dom = base(&["--dump-dom"]);
    let dom = String::from_utf8_lossy(&dom.stdout);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let figs = figures_of(&md).len();
    assert_eq!(dom.matches("<figure").count(), figs, "figures in the DOM");
    assert!(dom.matches("<svg").count() >= figs);
    println!("chromium rendered the {what}'s report.html: {figs} figures, screenshot {size} bytes");
}

/// A campaign of the spec `text` (with `vehicle = "<root>/vehicles/<vehicle>"`) in `name`'s
/// folder: its report.md and summary.json.
fn small_campaign(name: &str, vehicle: &str, text: &str) -> (String, serde_json::Value, PathBuf) {
    let dir = common::tmp_dir("report", name);
    let veh = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("vehicles")
        .join(vehicle);
    let spec = dir.join("spec.toml");
    std::fs::write(
        &spec,
        format!(
            "name = \"{name}\"\nvehicle = \"{}\"\nruns = 40\nchunk = 20\nbackend = \"cpu\"\n{text}",
            veh.display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let o = run(&spec, &common::campaign_options(&out)).unwrap();
    assert!(o.complete);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let s =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (md, s, out)
}

/// A one-stage vehicle has no staging: no alpha-at-staging row or figure, its staging columns
/// null in the parts (never NaN), no "run -1" and no NaN anywhere in the report.
#[test]
fn a_one_stage_report_shows_no_staging_and_no_nan() {
    let (md, s, out) = small_campaign(
        "one_stage",
        "upper_stage.toml",
        "[dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n",
    );
    assert!(!md.contains("alpha at staging"), "a staging row:\n{md}");
    assert!(!md.contains("alpha_at_staging.svg"));
    assert!(!md.contains("At each separation") && !md.contains("at separation"));
    assert_eq!(s["t_sep1_s.worst_run"], serde_json::Value::Null);
    assert!(md.contains("one stage, so there is no staging"));
    for bad in ["NaN", "nan", "run -1"] {
        assert!(!md.contains(bad), "{bad} in the report");
    }
    assert_eq!(s["alpha_at_staging_deg.worst_run"], serde_json::Value::Null);
    let f = std::fs::File::open(out.join("runs/part-00000.parquet")).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    let (mut nulls, mut rows) = (0, 0);
    for batch in reader {
        let b = batch.unwrap();
        let c = b.column_by_name("alpha_at_staging_deg").unwrap();
        nulls += arrow::array::Array::null_count(c.as_ref());
        for col in separation_columns(&[1, 2]) {
            let c = b.column_by_name(&col).unwrap();
            assert_eq!(
                arrow::array::Array::null_count(c.as_ref()),
                b.num_rows(),
                "{col}"
            );
        }
        rows += b.num_rows();
        let t = b.column_by_name("t_f_s").unwrap();
        assert_eq!(arrow::array::Array::null_count(t.as_ref()), 0);
    }
    assert_eq!((nulls, rows), (20, 20), "every run's staging is null");
}

/// Every separation column of the separations `ks` (sim::separation's registry).
fn separation_columns(ks: &[usize]) -> Vec<String> {
    use ascentmc::sim::separation::AtSeparation;
    ks.iter()
        .flat_map(|k| {
            AtSeparation::OUTPUTS
                .iter()
                .map(move |o| o.columns[k - 1].to_string())
        })
        .collect()
}

/// The ok runs' values of the columns `cols` in a campaign's parts: for each column, the
/// values (None for null).
fn ok_columns(out: &std::path::Path, cols: &[String]) -> Vec<Vec<Option<f64>>> {
    use arrow::array::{Array, Float64Array, StringArray};
    let mut v = vec![Vec::new(); cols.len()];
    for part in std::fs::read_dir(out.join("runs")).unwrap() {
        let f = std::fs::File::open(part.unwrap().path()).unwrap();
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
            .unwrap()
            .build()
            .unwrap();
        for batch in reader {
            let b = batch.unwrap();
            let status = b.column_by_name("status").unwrap();
            let status = status.as_any().downcast_ref::<StringArray>().unwrap();
            for (j, col) in cols.iter().enumerate() {
                let c = b.column_by_name(col).unwrap();
                let c = c.as_any().downcast_ref::<Float64Array>().unwrap();
                for i in 0..b.num_rows() {
                    if status.value(i) == "ok" {
                        v[j].push(c.is_valid(i).then(|| c.value(i)));
                    }
                }
            }
        }
    }
    v
}

/// A three-stage vehicle's parts hold both separations of every run that reached orbit, the
/// second after the first and higher, faster, in thinner air; its report has a row for each
/// quantity at each; a two-stage vehicle's has none for a second separation it does not have.
#[test]
fn each_separation_has_its_columns_and_its_report_rows() {
    let disp = "[dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n";
    let (md, s, out) = small_campaign("three_separations", "three_stage.toml", disp);
    for k in [1, 2] {
        for q in ["t", "h", "V", "qbar", "alpha", "q"] {
            assert!(
                md.contains(&format!("{q} at separation {k} [")),
                "{q} at {k}:\n{md}"
            );
        }
    }
    let cols = separation_columns(&[1, 2]);
    let v = ok_columns(&out, &cols);
    let at = |name: &str| &v[cols.iter().position(|c| c == name).unwrap()];
    let n = at("t_sep1_s").len();
    assert!(n > 30, "{n} runs reached orbit");
    for col in &v {
        assert!(
            col.iter().all(Option::is_some),
            "a null separation output on orbit"
        );
    }
    let x = |name: &str, i: usize| at(name)[i].unwrap();
    for i in 0..n {
        assert!(x("t_sep2_s", i) > x("t_sep1_s", i) + 10.0);
        assert!(x("h_at_sep2_km", i) > x("h_at_sep1_km", i));
        assert!(x("v_at_sep2_mps", i) > x("v_at_sep1_mps", i));
        assert!(x("qbar_at_sep2_pa", i) < x("qbar_at_sep1_pa", i));
    }
    // The first separation's alpha is the one the studies call alpha at staging.
    assert_eq!(s["alpha_at_sep1_deg.mean"], s["alpha_at_staging_deg.mean"]);

    let (md, s, out) = small_campaign("one_separation", "small_two_stage.toml", disp);
    assert!(md.contains("alpha at separation 1 [deg]"), "{md}");
    assert!(
        !md.contains("at separation 2"),
        "a second separation's row:\n{md}"
    );
    assert_eq!(s["t_sep2_s.worst_run"], serde_json::Value::Null);
    let v = ok_columns(&out, &separation_columns(&[1, 2]));
    let (first, second) = v.split_at(v.len() / 2);
    assert!(first.iter().flatten().all(Option::is_some));
    assert!(second.iter().flatten().all(Option::is_none));
}

/// A campaign with no run on orbit says so, with no NaN and no statistics of nothing.
#[test]
fn a_report_with_no_run_on_orbit_says_so() {
    // Half the thrust: every run falls back.
    let (md, s, _) = small_campaign(
        "no_orbit",
        "small_two_stage.toml",
        "[dispersions]\nthrust_scale = { dist = \"uniform\", lo = -0.52, hi = -0.48 }\n",
    );
    assert_eq!(s["status.ok"].as_f64().unwrap_or(0.0), 0.0, "{s}");
    assert!(md.contains("No run reached orbit"), "{md}");
    for bad in ["NaN", "nan", "run -1", "Perigee bias"] {
        assert!(!md.contains(bad), "{bad} in the report:\n{md}");
    }
}
