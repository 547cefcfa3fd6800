//! `redplan animate` in a real browser: the pages of the default plan and of a UR5 plan are
//! loaded in headless Chromium at two instants (one from the address's `#t=`, one from
//! `--at`); after the page's script ran, the frames differ and the hand is drawn, in every view,
//! where the plan's forward kinematics put it (turned into pixels by the view's own scale and
//! origin); opened with neither, the page plays. Without Chromium these tests fail and say how
//! to install it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::{TempDir, redplan};
use redplan_core::Plan;
use redplan_core::scenario::ArmSpec;

/// The browser: `REDPLAN_CHROMIUM` or `chromium` on the PATH.
fn chromium() -> &'static str {
    static FOUND: OnceLock<String> = OnceLock::new();
    FOUND.get_or_init(|| {
        let program = std::env::var("REDPLAN_CHROMIUM").unwrap_or_else(|_| "chromium".to_string());
        match Command::new(&program).arg("--version").output() {
            Ok(out) if out.status.success() => program,
            other => panic!(
                "the animation tests need a headless Chromium and `{program} --version` failed ({other:?}). \
                 Install it with `apt-get install -y chromium` (Debian) or point REDPLAN_CHROMIUM at a \
                 Chromium binary"
            ),
        }
    })
}

/// The DOM of the page at `page` with `fragment` (`#t=...` or nothing) after its script ran.
fn dump_dom(page: &Path, fragment: &str, scratch: &TempDir) -> String {
    dump_dom_after(page, fragment, scratch, None)
}

/// [`dump_dom`], after `budget_ms` of the browser's virtual time when given (the page playing).
fn dump_dom_after(page: &Path, fragment: &str, scratch: &TempDir, budget_ms: Option<u32>) -> String {
    let url = format!("file://{}{fragment}", page.display());
    static RUNS: AtomicUsize = AtomicUsize::new(0);
    // A profile of its own: browsers of tests running at once do not share one.
    let profile = scratch.join(&format!("profile-{}", RUNS.fetch_add(1, Ordering::Relaxed)));
    let mut args = vec![
        "--headless".to_string(),
        "--no-sandbox".to_string(),
        "--disable-gpu".to_string(),
        format!("--user-data-dir={profile}"),
    ];
    args.extend(budget_ms.map(|ms| format!("--virtual-time-budget={ms}")));
    args.extend(["--dump-dom".to_string(), url.clone()]);
    let out = Command::new(chromium())
        .args(&args)
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium failed on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The start tag of the first element at or after `from` whose attributes hold `needle`.
fn tag_with<'a>(dom: &'a str, from: usize, needle: &str) -> Option<(usize, &'a str)> {
    let at = from + dom[from..].find(needle)?;
    let start = dom[..at].rfind('<')?;
    let end = at + dom[at..].find('>')?;
    Some((start, &dom[start..=end]))
}

fn attr<'a>(tag: &'a str, name: &str) -> &'a str {
    let key = format!(" {name}=\"");
    let at = tag.find(&key).unwrap_or_else(|| panic!("no {name} in {tag}")) + key.len();
    &tag[at..at + tag[at..].find('"').unwrap()]
}

fn number(tag: &str, name: &str) -> f64 {
    attr(tag, name)
        .parse()
        .unwrap_or_else(|e| panic!("{name} in {tag}: {e}"))
}

/// One view as the browser left it.
#[derive(Debug)]
struct DrawnView {
    axes: (usize, usize),
    scale: f64,
    origin: (f64, f64),
    hand: (f64, f64),
    arm: String,
}

/// The time the page shows and its views.
fn read_frame(dom: &str) -> (f64, Vec<DrawnView>) {
    let (_, svg) = tag_with(dom, 0, "id=\"animation\"").expect("the animation's svg");
    let t = number(svg, "data-t");
    let mut views = Vec::new();
    let mut from = 0;
    while let Some((start, tag)) = tag_with(dom, from, "class=\"view\"") {
        let axis = |c: u8| usize::from(c - b'x');
        let axes = attr(tag, "data-axes").as_bytes();
        let (_, hand) = tag_with(dom, start, "class=\"hand\"").unwrap();
        let (_, arm) = tag_with(dom, start, "class=\"arm\"").unwrap();
        views.push(DrawnView {
            axes: (axis(axes[0]), axis(axes[1])),
            scale: number(tag, "data-scale"),
            origin: (number(tag, "data-origin-x"), number(tag, "data-origin-y")),
            hand: (number(hand, "cx"), number(hand, "cy")),
            arm: attr(arm, "points").to_string(),
        });
        from = start + tag.len();
    }
    (t, views)
}

/// The hand or tool point of sample `k` by the plan's forward kinematics of its joint angles.
fn hand_of(plan: &Plan, k: usize) -> [f64; 3] {
    let q = &plan.samples[k].q;
    match &plan.scenario.arm {
        ArmSpec::Planar(arm) => {
            let p = redplan_core::planar::kinematics::forward_kinematics(arm, q);
            [p[0], p[1], 0.0]
        }
        ArmSpec::Urdf(urdf) => {
            let p = urdf.load().unwrap().tool_pose(q).unwrap().translation.vector;
            [p.x, p.y, p.z]
        }
    }
}

/// Animates `plan_file`, loads the page at the instants of the samples 30 % and 70 % into the
/// plan (the first through `#t=`, the second through `--at`; the page's frames fall between
/// samples) and checks both frames against the plan, then that the page plays when opened
/// without either; returns the axes of the views.
fn check_in_browser(plan_file: &str, scratch: &TempDir) -> Vec<(usize, usize)> {
    let plan = Plan::from_file(Path::new(plan_file)).unwrap();
    let start = plan.samples[0].t;
    let duration = plan.samples.last().unwrap().t - start;
    let (k1, k2) = (plan.samples.len() * 3 / 10, plan.samples.len() * 7 / 10);
    let (t1, t2) = (plan.samples[k1].t - start, plan.samples[k2].t - start);
    let playing = scratch.join("playing.html");
    let run = redplan(&["animate", plan_file, "--out", &playing]);
    run.assert_exit(0, &[]);
    assert!(run.stdout.contains("animation"), "{}", run.stdout);
    let frozen = scratch.join("frozen.html");
    redplan(&["animate", plan_file, "--out", &frozen, "--at", &t2.to_string()]).assert_exit(0, &[]);
    let text = std::fs::read_to_string(&playing).unwrap();
    // Self-contained: nothing is fetched (the one URL is the SVG namespace's name).
    assert!(
        !text.contains(" src=") && !text.contains("href="),
        "the page loads something"
    );
    assert_eq!(text.matches("http").count(), 1);
    assert!(text.len() < 400_000, "{} bytes", text.len());

    let first = dump_dom(Path::new(&playing), &format!("#t={t1}"), scratch);
    let second = dump_dom(Path::new(&frozen), "", scratch);
    let mut frames = Vec::new();
    for (dom, t, k) in [(&first, t1, k1), (&second, t2, k2)] {
        let (shown, views) = read_frame(dom);
        assert!(
            (shown - t).abs() <= 1e-9 * duration.max(1.0),
            "the page shows t = {shown}, not {t}"
        );
        let hand = hand_of(&plan, k);
        assert!(!views.is_empty());
        for view in &views {
            let expected = (
                view.origin.0 + view.scale * hand[view.axes.0],
                view.origin.1 - view.scale * hand[view.axes.1],
            );
            // The page interpolates the drawn points between frames 1/60 s of playback apart: a
            // few thousandths of a pixel off the kinematics on these plans.
            let miss = (view.hand.0 - expected.0).hypot(view.hand.1 - expected.1);
            assert!(
                miss < 0.1,
                "at t = {t} the hand is drawn at {:?}, the plan puts it at {expected:?} ({miss} px off) in {view:?}",
                view.hand
            );
        }
        frames.push(views);
    }
    let moved = frames[0]
        .iter()
        .zip(&frames[1])
        .map(|(a, b)| (a.hand.0 - b.hand.0).hypot(a.hand.1 - b.hand.1))
        .fold(0.0, f64::max);
    assert!(moved > 5.0, "the hand moved only {moved} px between the frames");
    assert!(frames[0].iter().zip(&frames[1]).any(|(a, b)| a.arm != b.arm));

    // Without `#t=` the page plays: after some of the browser's (virtual) time it is past the
    // start. A loaded machine may start the page's clock late, so longer budgets follow.
    let shown = [1000, 5000, 20000]
        .into_iter()
        .map(|budget| read_frame(&dump_dom_after(Path::new(&playing), "", scratch, Some(budget))).0)
        .find(|&shown| shown > 0.0)
        .unwrap_or(0.0);
    assert!(
        shown > 0.0 && shown <= duration,
        "the playing page shows t = {shown}"
    );
    frames[0].iter().map(|v| v.axes).collect()
}

#[test]
fn the_default_plan_moves_in_the_browser_as_planned() {
    let scratch = TempDir::new("animate-default");
    let plan = scratch.join("plan.json");
    redplan(&["plan", "-q", "--bound-budget", "0", "--out", &plan]).assert_exit(0, &[]);
    let axes = check_in_browser(&plan, &scratch);
    // The whole arm and, the circle being small beside it, the region near the hand.
    assert_eq!(axes, vec![(0, 1), (0, 1)]);
}

#[test]
fn a_ur5_plan_moves_in_three_views_as_planned() {
    let scratch = TempDir::new("animate-ur5");
    let scenario = scratch.join("ur5.toml");
    let example = redplan(&["scenario", "--example", "ur5-weld-line"]);
    example.assert_exit(0, &[]);
    std::fs::write(&scenario, example.stdout).unwrap();
    let plan = scratch.join("plan.json");
    redplan(&[
        "plan",
        &scenario,
        "--planner",
        "fixed",
        "-q",
        "--bound-budget",
        "0",
        "--out",
        &plan,
    ])
    .assert_exit(0, &[]);
    let axes = check_in_browser(&plan, &scratch);
    assert_eq!(axes, vec![(0, 1), (0, 2), (1, 2)]);
}

#[test]
fn bad_input_and_unwritable_output_are_named() {
    let scratch = TempDir::new("animate-bad");
    let missing = scratch.join("no-such-plan.json");
    redplan(&["animate", &missing, "--out", &scratch.join("a.html")]).assert_exit(2, &["no-such-plan.json"]);
    let plan = scratch.join("plan.json");
    redplan(&[
        "plan",
        "-q",
        "--planner",
        "fixed",
        "--bound-budget",
        "0",
        "--out",
        &plan,
    ])
    .assert_exit(0, &[]);
    let unwritable = scratch.join("no-such-dir/a.html");
    redplan(&["animate", &plan, "--out", &unwritable]).assert_exit(3, &["no-such-dir"]);
    for at in ["-0.001", "1e3", "NaN"] {
        redplan(&["animate", &plan, "--out", &scratch.join("a.html"), "--at", at]).assert_exit(2, &["--at"]);
    }
}
