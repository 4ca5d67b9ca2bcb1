//! A swarm across two hosts, each host a Linux network namespace
//! of its own joined by a veth pair, the non-main host's processes in a
//! mount namespace with private tmpfs on /dev/shm and /tmp: only the veth
//! carries what crosses hosts. Needs root; without it (or without network
//! namespaces) each test says why and passes without flying.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use orchestrator::soak::hosts::Namespaces;

use crate::harness::{self, Run};
use crate::machine::Share;

/// Two namespaced hosts, `main` and `b` (`orchestrator::soak::hosts`).
struct Hosts(Namespaces);

impl Hosts {
    fn create() -> Result<Self, String> {
        Namespaces::create().map(Self).map_err(|e| e.to_string())
    }

    fn endpoint(&self) -> String {
        self.0.endpoint()
    }

    /// `orchestrator up` on the main host, in the background, and its
    /// share of the machine (`machine`), held until it ends.
    fn up(&self, scenario: &str, dir: &Path, extra: &[&str]) -> (Child, Share) {
        let bins = harness::bin_dir();
        let mut cmd = self.0.on_main(&bins.join("orchestrator"));
        cmd.args(["up", scenario, "--out"])
            .arg(dir)
            .arg("--bin-dir")
            .arg(bins)
            .args(["--listen", &self.endpoint()])
            .args(extra);
        if !extra.contains(&"--join-timeout") {
            cmd.args(["--join-timeout", "60"]);
        }
        // Not lowered for lock-step (`Share::prepare`): the link between the
        // hosts holds a lease on the wall clock whatever the run's clock.
        (spawn(cmd), Share::of(extra))
    }

    /// `orchestrator join` on host b, with /dev/shm and /tmp of its own;
    /// the checkout and the target directory stay visible.
    fn join(&self, host: &str, dir: &Path, extra: &[&str]) -> Child {
        let bins = harness::bin_dir();
        let line = format!(
            "{} join {} --host {host} --out {} --bin-dir {} {}",
            bins.join("orchestrator").display(),
            self.endpoint(),
            dir.display(),
            bins.display(),
            extra.join(" ")
        );
        let root = harness::root();
        let exe = Path::new(env!("CARGO_BIN_EXE_e2e-orchestrator"));
        let target = exe.parent().unwrap_or(exe);
        spawn(self.0.on_b(&[&root, target], &line))
    }
}

fn spawn(mut cmd: Command) -> Child {
    cmd.current_dir(harness::root())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting a host")
}

/// Two hosts, or `None` after saying why the test cannot fly here.
fn hosts_or_skip(test: &str) -> Option<Hosts> {
    match Hosts::create() {
        Ok(h) => Some(h),
        Err(why) => {
            eprintln!("{test}: skipped, {why}");
            None
        }
    }
}

/// A copy of `scenario` with the vehicles `on_b` (indices) flying on host b.
fn split(scenario: &str, name: &str, on_b: &[usize]) -> String {
    let text = std::fs::read_to_string(harness::root().join(scenario)).unwrap();
    let mut out = String::new();
    let mut index = 0;
    for line in text.lines() {
        out.push_str(line);
        out.push('\n');
        if line.trim_start().starts_with("[[vehicles]]") {
            if on_b.contains(&index) {
                out.push_str("host = \"b\"\n");
            }
            index += 1;
        }
    }
    let dir = harness::run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(Path::new(scenario).file_name().unwrap());
    std::fs::write(&file, out).unwrap();
    file.display().to_string()
}

/// Waits for `child` at most `limit`, killing it past that.
fn wait(mut child: Child, limit: Duration, what: &str) -> Output {
    let until = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{what} still running after {limit:?}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// Flies `scenario` split over two hosts; returns the main host's run and
/// the joined host's output.
fn fly_split(hosts: &Hosts, scenario: &str, name: &str) -> (Run, Output) {
    fly_split_with(hosts, scenario, name, &[])
}

/// As [`fly_split`], `up` given `extra`.
fn fly_split_with(hosts: &Hosts, scenario: &str, name: &str, extra: &[&str]) -> (Run, Output) {
    let dir = harness::run_dir(name);
    let b_dir: PathBuf = harness::run_dir(&format!("{name}-b"));
    let (main, _share) = hosts.up(scenario, &dir, extra);
    let b = hosts.join("b", &b_dir, &[]);
    let main = wait(main, Duration::from_secs(240), "up");
    let b = wait(b, Duration::from_secs(30), "join");
    assert!(
        dir.join("summary.json").is_file(),
        "{name}: no summary.json\nup's stderr:\n{}\njoin's stderr:\n{}",
        stderr(&main),
        stderr(&b)
    );
    (harness::load_run(dir, main), b)
}

fn assert_same_trace(single: &Run, split: &Run, b: &Output) {
    let a = std::fs::read(single.dir.join("trace.csv")).unwrap();
    let s = std::fs::read(split.dir.join("trace.csv")).unwrap();
    assert!(
        a == s,
        "trace.csv differs across hosts ({} vs {} bytes); split run: {}\nstderr:\n{}\njoined host:\n{}",
        a.len(),
        s.len(),
        split.outcome(),
        split.stderr(),
        String::from_utf8_lossy(&b.stderr)
    );
}

fn exactly_as_on_one_host(scenario: &str, name: &str, on_b: &[usize]) {
    let Some(hosts) = hosts_or_skip(name) else {
        return;
    };
    let file = split(scenario, name, on_b);
    let (split_run, b) = fly_split(&hosts, &file, name);
    assert!(
        b.status.success(),
        "join failed:\n{}",
        String::from_utf8_lossy(&b.stderr)
    );
    let single = harness::up(scenario, &format!("{name}-single"), &[]);
    assert!(single.outcome().is_completed(), "{}", single.stderr());
    assert_same_trace(&single, &split_run, &b);
    let hosts_of: Vec<&str> = split_run.summary["agents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["host"].as_str().unwrap())
        .collect();
    let expected: Vec<&str> = (0..hosts_of.len())
        .map(|i| if on_b.contains(&i) { "b" } else { "main" })
        .collect();
    assert_eq!(hosts_of, expected, "summary.json: each agent's host");
    // The joined host's logs end up in the main host's run directory.
    for i in on_b {
        let log = split_run.dir.join(format!("logs/b/agent-{i}.log"));
        assert!(log.is_file(), "no {}", log.display());
    }
    assert!(split_run.dir.join("logs/b/bridge.log").is_file());
}

#[test]
fn los_chokepoint_split_three_and_two_flies_exactly_as_on_one_host() {
    exactly_as_on_one_host("scenarios/los-chokepoint.toml", "mh-los", &[3, 4]);
}

#[test]
fn containment_split_four_and_four_flies_exactly_as_on_one_host() {
    exactly_as_on_one_host(
        "scenarios/containment.toml",
        "mh-containment",
        &[1, 3, 5, 7],
    );
}

/// A join output's error text.
fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_peers_are_refused_and_the_run_flies_on() {
    let Some(hosts) = hosts_or_skip("bad_peers") else {
        return;
    };
    let name = "mh-bad-peers";
    let file = split("scenarios/los-chokepoint.toml", name, &[3, 4]);
    let dir = harness::run_dir(name);
    let (main, _share) = hosts.up(&file, &dir, &[]);
    let stranger = hosts.join("c", &harness::run_dir(&format!("{name}-c")), &[]);
    let stranger = wait(stranger, Duration::from_secs(60), "join --host c");
    assert!(!stranger.status.success(), "host c joined");
    assert!(
        stderr(&stranger).contains("the scenario has no host \"c\""),
        "{}",
        stderr(&stranger)
    );
    let old = hosts.join(
        "b",
        &harness::run_dir(&format!("{name}-v")),
        &["--wire-version", "7"],
    );
    let old = wait(old, Duration::from_secs(60), "join --wire-version 7");
    assert!(!old.status.success(), "a peer of wire version 7 joined");
    assert!(
        stderr(&old).contains(&format!(
            "speaks wire version 7, this run speaks {}",
            shared::wire::VERSION
        )),
        "{}",
        stderr(&old)
    );
    // Neither disturbed the run: host b still joins and the swarm flies.
    let b = hosts.join("b", &harness::run_dir(&format!("{name}-b")), &[]);
    let main = wait(main, Duration::from_secs(240), "up");
    let b = wait(b, Duration::from_secs(30), "join");
    assert_both_completed(&harness::load_run(dir, main), &b);
}

/// The main host's run completed and host b's `join` ended well.
fn assert_both_completed(run: &Run, b: &Output) {
    assert!(
        run.outcome().is_completed(),
        "{}\n{}",
        run.outcome(),
        run.stderr()
    );
    assert!(b.status.success(), "{}", stderr(b));
}

#[test]
fn a_host_missing_is_named_when_up_gives_up() {
    let Some(hosts) = hosts_or_skip("missing_host") else {
        return;
    };
    let name = "mh-missing";
    let file = split("scenarios/los-follow.toml", name, &[4]);
    let dir = harness::run_dir(name);
    let (main, _share) = hosts.up(&file, &dir, &["--join-timeout", "2"]);
    let out = wait(main, Duration::from_secs(60), "up");
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("host b has not joined"), "{err}");
    assert!(err.contains("vehicles 4 fly there"), "{err}");
}

#[test]
fn a_host_lost_mid_flight_is_named_and_its_vehicles_lost() {
    let Some(hosts) = hosts_or_skip("lost_host") else {
        return;
    };
    let name = "mh-lost";
    let file = split("scenarios/los-chokepoint.toml", name, &[3, 4]);
    let dir = harness::run_dir(name);
    let b_dir = harness::run_dir(&format!("{name}-b"));
    let (main, _share) = hosts.up(&file, &dir, &[]);
    let mut b = hosts.join("b", &b_dir, &[]);
    await_mid_flight(&dir);
    // Every process of host b dies with its orchestrator (PR_SET_PDEATHSIG).
    b.kill().unwrap();
    let _ = b.wait();
    let main = wait(main, Duration::from_secs(240), "up");
    let run = harness::load_run(dir, main);
    let lost = run.events("host_lost");
    assert_eq!(
        lost.len(),
        1,
        "{:?}\n{}",
        run.summary["events"],
        run.stderr()
    );
    assert_eq!(lost[0]["host"], "b");
    let gone: Vec<u64> = run
        .events("agent_lost")
        .iter()
        .map(|e| e["id"].as_u64().unwrap())
        .collect();
    assert!(
        gone.contains(&3) && gone.contains(&4),
        "agents lost: {gone:?}"
    );
    assert!(
        run.outcome().is_completed() || format!("{}", run.outcome()).contains("host b"),
        "{}",
        run.outcome()
    );
    assert_nothing_left(&b_dir, &run.dir);
}

/// Flies `scenario` in real time with vehicles `on_b` on host b, over a
/// radio of 20 ms +- 5 ms delay and 5 % beacon loss between the hosts.
fn over_a_bad_radio(scenario: &str, name: &str, on_b: &[usize]) {
    // The wall clock's share before the hosts' turn, as the soak takes
    // them: a test waiting for its turn never holds up one that has it.
    let _share = Share::wall_clock();
    let Some(hosts) = hosts_or_skip(name) else {
        return;
    };
    let file = split(scenario, name, on_b);
    let radio =
        "\n[network]\nradio = { delay_ms = 20.0, jitter_ms = 5.0, loss = 0.05, seed = 7 }\n";
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, format!("{text}{radio}")).unwrap();
    let (run, b) = fly_split_with(&hosts, &file, name, &["--clock", "realtime"]);
    assert_both_completed(&run, &b);
    assert_eq!(run.summary["collisions"].as_array().unwrap().len(), 0);
}

#[test]
fn los_follow_in_real_time_over_a_bad_radio_completes() {
    over_a_bad_radio("scenarios/los-follow.toml", "mh-rt-follow", &[3, 4]);
}

#[test]
fn los_chokepoint_in_real_time_over_a_bad_radio_completes() {
    over_a_bad_radio("scenarios/los-chokepoint.toml", "mh-rt-chokepoint", &[3, 4]);
}

/// Flies los-chokepoint split 3/2 and, mid-flight, sends Ctrl-C (SIGINT)
/// to the orchestrator of host `on` (`main`: `up`, `b`: `join`); the run
/// must end on both hosts, `up` naming the interruption, with nothing left
/// running.
fn interrupted_on(on: &str) {
    let name = format!("mh-int-{on}");
    let Some(hosts) = hosts_or_skip(&name) else {
        return;
    };
    let file = split("scenarios/los-chokepoint.toml", &name, &[3, 4]);
    let dir = harness::run_dir(&name);
    let b_dir = harness::run_dir(&format!("{name}-b"));
    let (main, _share) = hosts.up(&file, &dir, &[]);
    let b = hosts.join("b", &b_dir, &[]);
    await_mid_flight(&dir);
    assert_ls_on_b_shows_a_step(b.id(), &b_dir);
    let pid = if on == "main" { main.id() } else { b.id() };
    // SAFETY: signalling a child of this test.
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let main = wait(main, Duration::from_secs(30), "up");
    let b = wait(b, Duration::from_secs(30), "join");
    let run = harness::load_run(dir, main);
    let outcome = format!("{}", run.outcome());
    let expected = if on == "main" {
        "interrupted".to_string()
    } else {
        format!("interrupted on host {on}")
    };
    assert!(outcome.contains(&expected), "{outcome}\n{}", run.stderr());
    assert!(
        run.events("host_lost").is_empty(),
        "an interruption is no lost host: {:?}\njoined host:\n{}",
        run.summary["events"],
        stderr(&b)
    );
    assert_nothing_left(&b_dir, &run.dir);
}

#[test]
fn ctrl_c_on_the_main_host_ends_the_run_on_both() {
    interrupted_on("main");
}

#[test]
fn ctrl_c_on_a_joined_host_ends_the_run_on_both() {
    interrupted_on("b");
}

#[test]
fn profile_across_hosts_reports_remote_hops_beside_a_zenoh_baseline() {
    let name = "mh-profile";
    let Some(hosts) = hosts_or_skip(name) else {
        return;
    };
    let file = split("scenarios/los-follow.toml", name, &[3, 4]);
    let (run, b) = fly_split_with(&hosts, &file, name, &["--profile"]);
    assert_both_completed(&run, &b);
    let latency: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.dir.join("latency.json")).unwrap())
            .unwrap();
    // As on one host (tests/e2e/profile.rs), but the local keys count only
    // the main host's agents 0..3, each hearing its 2 local neighbours of 4:
    // a remote stamp is another host's clock.
    let steps = run.summary["steps"].as_u64().unwrap() + 2;
    let expected = [
        ("state", steps * 3),
        ("beacon", steps * 3 * 2),
        ("command", steps * 3),
        ("end_to_end", steps * 3),
        ("compute", steps * 3),
    ];
    for (hop, count) in expected {
        let h = &latency["hops"][hop];
        assert_eq!(h["count"].as_u64(), Some(count), "hop {hop}: {h}");
    }
    let remote = &latency["remote"];
    assert_eq!(
        remote["end_to_end"]["count"].as_u64(),
        Some(steps * 2),
        "{remote}"
    );
    assert_eq!(
        remote["baseline_zenoh"]["count"].as_u64(),
        Some(500),
        "{remote}"
    );
    for key in ["end_to_end", "baseline_zenoh"] {
        assert!(remote[key]["p50_us"].as_f64().unwrap() > 0.0, "{remote}");
    }
}

/// `orchestrator ls --json` on host b (in the namespaces of its `join`,
/// pid `join`) shows the run at a step past 0 once the swarm flies there.
fn assert_ls_on_b_shows_a_step(join: u32, b_dir: &Path) {
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        let out = Command::new("nsenter")
            .args(["-t", &join.to_string(), "-m", "-n"])
            .arg(harness::bin_dir().join("orchestrator"))
            .args(["ls", "--json"])
            .output()
            .expect("nsenter");
        let runs: serde_json::Value =
            serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
        let here = b_dir.display().to_string();
        let step = runs.as_array().into_iter().flatten().find_map(|r| {
            (r["run_dir"].as_str() == Some(here.as_str())).then(|| r["step"].as_u64())?
        });
        if step.is_some_and(|s| s > 0) {
            return;
        }
        assert!(
            Instant::now() < until,
            "ls on host b: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Until the recorder has written steps: mid-flight.
fn await_mid_flight(dir: &Path) {
    let trace = dir.join("trace.csv");
    let until = Instant::now() + Duration::from_secs(120);
    while std::fs::read(&trace).map_or(0, |t| t.len()) < 20_000 {
        assert!(Instant::now() < until, "the split swarm never flew");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// No process of either host's run is left.
fn assert_nothing_left(b_dir: &Path, run_dir: &Path) {
    let mut left = harness::processes_mentioning(&b_dir.display().to_string());
    left.extend(harness::processes_mentioning(
        &run_dir.display().to_string(),
    ));
    assert!(left.is_empty(), "still running: {left:?}");
}

/// A kill scheduled for a vehicle flying on host b reaches it: host b's
/// part injects it at the step it flies, the main host finds the vehicle
/// lost and the survivors finish the mission.
#[test]
fn a_kill_scheduled_on_a_joined_host_reaches_its_vehicle() {
    let name = "mh-fault-on-b";
    let Some(hosts) = hosts_or_skip(name) else {
        return;
    };
    let file = split("scenarios/los-chokepoint.toml", name, &[3, 4]);
    let text = std::fs::read_to_string(&file).unwrap();
    let fault = "\n[[faults]]\nagent = 4\nat_step = 100\nkind = \"kill\"\n";
    std::fs::write(&file, text + fault).unwrap();
    let (run, b) = fly_split(&hosts, &file, name);
    let lost: Vec<u64> = run
        .events("agent_lost")
        .iter()
        .filter(|e| e["id"] == 4)
        .filter_map(|e| e["step"].as_u64())
        .collect();
    assert!(
        lost.first().is_some_and(|s| *s >= 100),
        "{:?}\njoined host:\n{}",
        run.summary["events"],
        stderr(&b)
    );
    assert!(
        run.outcome().is_completed(),
        "{}\n{}",
        run.outcome(),
        run.stderr()
    );
}
