//! Runs that go wrong leave earlier outputs as they were: a bad input found
//! late, a full disk, SIGINT and SIGTERM mid-render and at random moments
//! beside busy processes, a commit that fails halfway, SIGKILL of a render
//! or a solve followed by a new run, and outputs that are not regular
//! files. Each case checks that the earlier outputs are byte-identical (or,
//! for a signal that lands after the commit, the whole new set), that no
//! staging directory or temporary file is left (after the next run, for
//! SIGKILL), and that no device or FIFO is replaced. The renders run on the CPU backend, so that
//! these tests need no GPU.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use alhazen::io::{read_npz_f64, write_points_npy};
use glam::DVec3;

fn alhazen() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alhazen"))
}

/// A scene with two grids and, last, a points set reading `points`.
fn scene(dir: &Path, points: &str, width: u32) -> PathBuf {
    let text = format!(
        r#"
name = "bad-runs"
outputs = ["normal", "mask", "irradiance"]
backend = "cpu"

[sphere]
centre = [0.0, 0.0, 0.0]
radius = 1.0

[[lights]]
position = [2.0, 3.0, 2.0]
intensity = 100.0

[[receivers]]
kind = "environment"
name = "environment"
centre = [0.0, 0.0, 0.0]
radius = 6.0
resolution = [{width}, {height}]

[[receivers]]
kind = "plane"
name = "wall"
corner = [6.0, -2.5, -2.0]
edge_u = [-12.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 6.0]
resolution = [{width}, {height}]

[[receivers]]
kind = "points"
name = "probes"
path = "{points}"
"#,
        height = width / 2
    );
    static SCENES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = SCENES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("scene{k}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn probes(dir: &Path) {
    let points: Vec<DVec3> = (0..50)
        .map(|i| DVec3::new(3.0 + i as f64 * 0.1, 2.0, 1.0))
        .collect();
    write_points_npy(&dir.join("probes.npy"), &Default::default(), &points).unwrap();
}

/// Every file under `dir`: relative path → (length, hash of the bytes).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (usize, u64)> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if entry.file_type().unwrap().is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).unwrap().to_path_buf();
                let bytes = std::fs::read(&path).unwrap();
                let mut hasher = std::hash::DefaultHasher::new();
                std::hash::Hash::hash(&bytes, &mut hasher);
                files.insert(rel, (bytes.len(), std::hash::Hasher::finish(&hasher)));
            }
        }
    }
    files
}

/// Names in `dir` that a run leaves only while it runs: staging
/// directories and the temporary files of atomic writes.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".alhazen-staging-") || n.ends_with(".tmp"))
        .collect()
}

/// A first, good render into `out`: the outputs every later case must keep.
/// `alhazen render SCENE --npz --out OUT`.
fn render_npz(scene: &Path, out: &Path) -> std::process::Output {
    alhazen()
        .args(["render", scene.to_str().unwrap(), "--npz", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

fn good_render(dir: &Path, out: &Path) -> BTreeMap<PathBuf, (usize, u64)> {
    probes(dir);
    let scene = scene(dir, "probes.npy", 64);
    let run = render_npz(&scene, out);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let before = snapshot(out);
    assert!(before.contains_key(Path::new("summary.json")), "{before:?}");
    before
}

#[test]
fn a_missing_points_file_in_the_last_set_writes_nothing() {
    let tmp = common::temp_dir("missing-points");
    let out = tmp.path().join("out");
    let before = good_render(tmp.path(), &out);
    let scene = scene(tmp.path(), "missing.npy", 64);
    let run = render_npz(&scene, &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("receivers[2].path"), "{stderr}");
    assert!(stderr.contains("missing.npy"), "{stderr}");
    assert_eq!(
        stderr.matches("missing.npy").count(),
        1,
        "said once: {stderr}"
    );
    assert_eq!(snapshot(&out), before);
    assert!(leftovers(&out).is_empty());
}

#[test]
fn a_nan_row_in_the_last_set_writes_nothing() {
    let tmp = common::temp_dir("nan-points");
    let out = tmp.path().join("out");
    let before = good_render(tmp.path(), &out);
    let mut points = vec![DVec3::new(3.0, 2.0, 1.0); 10];
    points[7].y = f64::NAN;
    write_points_npy(&tmp.path().join("nan.npy"), &Default::default(), &points).unwrap();
    let scene = scene(tmp.path(), "nan.npy", 64);
    let run = alhazen()
        .args(["render", scene.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("row 7"), "{stderr}");
    assert_eq!(snapshot(&out), before);
    assert!(leftovers(&out).is_empty());
}

#[cfg(unix)]
#[test]
fn a_full_disk_gives_one_clear_error_and_writes_nothing() {
    let tmp = common::temp_dir("full-disk");
    let out = tmp.path().join("out");
    let before = good_render(tmp.path(), &out);
    // A file-size limit in the child, with SIGXFSZ ignored, so that a write
    // past it fails with EFBIG as on a full disk: 256 KiB stops a 512 × 256
    // render while it streams its arrays; 1000 KiB lets every array of a
    // 256 × 128 render through and stops the `.npz` that gathers them.
    for (width, limit_kib) in [(512, 256), (256, 1000)] {
        let scene = scene(tmp.path(), "probes.npy", width);
        let run = Command::new("bash")
            .arg("-c")
            .arg(format!("trap '' XFSZ; ulimit -f {limit_kib}; exec \"$@\""))
            .arg("bash")
            .arg(env!("CARGO_BIN_EXE_alhazen"))
            .args(["render", scene.to_str().unwrap(), "--npz", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "one line: {stderr}");
        assert!(lines[0].starts_with("error: cannot write "), "{stderr}");
        assert!(lines[0].contains("too large"), "{stderr}");
        // It names the output, not a temporary or the staging directory.
        assert!(
            !stderr.contains(".tmp") && !stderr.contains("staging"),
            "{stderr}"
        );
        assert!(!stderr.contains("ZipWriter"), "{stderr}");
        assert_eq!(snapshot(&out), before, "{width}");
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
    }
}

/// Starts a render long enough to be interrupted and waits until it has
/// begun writing into its staging directory.
#[expect(
    clippy::zombie_processes,
    reason = "the child is returned for the caller to signal and wait for; on a timeout it is killed and waited for here"
)]
fn start_long_render(dir: &Path, out: &Path) -> Child {
    let scene = scene(dir, "probes.npy", 2048);
    let mut child = alhazen()
        .args(["render", scene.to_str().unwrap(), "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let staged_files = std::fs::read_dir(out)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".alhazen-staging-")
            })
            .filter_map(|e| std::fs::read_dir(e.path()).ok())
            .map(|d| d.count())
            .sum::<usize>();
        if staged_files > 0 {
            return child;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the render never started writing");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, name: &str) {
    // bash's builtin kill: no procps needed.
    let status = Command::new("bash")
        .args(["-c", &format!("kill -{name} {}", child.id())])
        .status()
        .unwrap();
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_mid_render_clean_up() {
    for (name, code) in [("INT", 130), ("TERM", 143)] {
        let tmp = common::temp_dir(&format!("sig{name}"));
        let out = tmp.path().join("out");
        let before = good_render(tmp.path(), &out);
        let child = start_long_render(tmp.path(), &out);
        signal(&child, name);
        let run = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(code), "SIG{name}: {stderr}");
        assert_eq!(snapshot(&out), before, "SIG{name}");
        assert!(
            leftovers(&out).is_empty(),
            "SIG{name}: {:?}",
            leftovers(&out)
        );
    }
}

#[cfg(unix)]
#[test]
fn staging_left_by_sigkill_is_swept_by_the_next_run() {
    let tmp = common::temp_dir("sigkill");
    let out = tmp.path().join("out");
    let before = good_render(tmp.path(), &out);
    let mut child = start_long_render(tmp.path(), &out);
    signal(&child, "KILL");
    child.wait().unwrap();
    assert_eq!(snapshot_outside_staging(&out), before);
    assert_eq!(leftovers(&out).len(), 1, "SIGKILL leaves its staging");
    // The next run in that directory sweeps it.
    let again = good_render(tmp.path(), &out);
    // The same files (summary.json differs in its timings).
    assert!(again.keys().eq(before.keys()), "{again:?}");
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

/// Processes that keep the cores busy beside a run, until dropped.
struct Busy(Vec<Child>);

impl Busy {
    fn start(n: usize) -> Busy {
        Busy(
            (0..n)
                .map(|_| {
                    Command::new("bash")
                        .args(["-c", "while :; do :; done"])
                        .spawn()
                        .unwrap()
                })
                .collect(),
        )
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The length and hash of the arrays in an `.npz`: its entries' times
/// differ from run to run.
fn npz_content(path: &Path) -> (usize, u64) {
    let mut zip = npyz::zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut hasher = std::hash::DefaultHasher::new();
    let mut len = 0;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut bytes).unwrap();
        std::hash::Hash::hash(&(entry.name(), &bytes), &mut hasher);
        len += bytes.len();
    }
    (len, std::hash::Hasher::finish(&hasher))
}

/// A snapshot without `summary.json` (its timings and paths differ from
/// run to run), `.npz` files by their arrays, and the resolution the
/// summary's first set says.
fn set_of(dir: &Path) -> (BTreeMap<PathBuf, (usize, u64)>, Option<u64>) {
    let mut files = snapshot(dir);
    files.remove(Path::new("summary.json"));
    for (name, content) in &mut files {
        if name.extension().is_some_and(|e| e == "npz") {
            *content = npz_content(&dir.join(name));
        }
    }
    let width = std::fs::read(dir.join("summary.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v["receivers"][0]["resolution"][0].as_u64());
    (files, width)
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_at_random_moments_under_load_leave_one_whole_set() {
    use std::os::unix::process::ExitStatusExt;
    let tmp = common::temp_dir("random-signals");
    let out = tmp.path().join("out");
    good_render(tmp.path(), &out);
    let old = set_of(&out);
    assert_eq!(old.1, Some(64));
    let _busy = Busy::start(2);
    let scene = scene(tmp.path(), "probes.npy", 128);
    let render = |out: &Path| {
        let mut run = alhazen();
        run.args([
            "render",
            scene.to_str().unwrap(),
            "--npz",
            "--format",
            "png,exr",
        ])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
        run
    };
    // The new set: what a whole run writes, and how long it takes here.
    let reference = tmp.path().join("reference");
    let t = Instant::now();
    let whole = render(&reference).output().unwrap();
    let took = t.elapsed();
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let new = set_of(&reference);
    assert_eq!(new.1, Some(128));
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let mut rng = common::Rng(seed);
    let mut interrupted = 0;
    for k in 0..8 {
        let (name, number) = if rng.f64() < 0.5 {
            ("INT", 2)
        } else {
            ("TERM", 15)
        };
        let delay = took.mul_f64(rng.range(0.0, 1.2));
        let child = render(&out).spawn().unwrap();
        std::thread::sleep(delay);
        signal(&child, name);
        let run = child.wait_with_output().unwrap();
        let what = format!(
            "try {k} (seed {seed}), SIG{name} after {delay:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let code = run.status.code();
        assert!(
            code == Some(0) || code == Some(128 + number) || run.status.signal() == Some(number),
            "{:?} {what}",
            run.status
        );
        interrupted += usize::from(code != Some(0));
        assert!(leftovers(&out).is_empty(), "{:?} {what}", leftovers(&out));
        let now = set_of(&out);
        assert!(
            now == old || now == new,
            "a mix of sets: {:?} {what}",
            now.0.keys()
        );
    }
    // The delays reach past the whole run: most tries are interrupted.
    assert!(interrupted > 0, "seed {seed}");
}

fn snapshot_outside_staging(dir: &Path) -> BTreeMap<PathBuf, (usize, u64)> {
    snapshot(dir)
        .into_iter()
        .filter(|(p, _)| !p.to_string_lossy().starts_with(".alhazen-staging-"))
        .collect()
}

/// `alhazen solve` of a few points onto `out`, on the CPU.
fn solve_to(dir: &Path, out: &Path) -> std::process::Output {
    let points = dir.join("solve-points.npy");
    write_points_npy(
        &points,
        &Default::default(),
        &[DVec3::new(0.0, 0.0, 3.0), DVec3::new(0.0, 0.0, -3.0)],
    )
    .unwrap();
    alhazen()
        .args(["solve", "--light", "0,0,5", "--backend", "cpu", "--points"])
        .arg(&points)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn is_npz_with_two_receivers(bytes: &[u8], dir: &Path) -> bool {
    let copy = dir.join("copy.npz");
    std::fs::write(&copy, bytes).unwrap();
    read_npz_f64(&copy, "status").is_ok_and(|(shape, s)| shape == [2] && s == [0.0, 1.0])
}

#[cfg(unix)]
#[test]
fn solve_writes_into_a_character_device_without_replacing_it() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = common::temp_dir("chardev");
    // A null device of our own where mknod is allowed (root), else the system's.
    let own = tmp.path().join("null");
    let made = Command::new("mknod")
        .arg(&own)
        .args(["c", "1", "3"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let device = if made {
        own
    } else {
        eprintln!("mknod is not permitted here: writing to /dev/null instead");
        PathBuf::from("/dev/null")
    };
    let run = solve_to(tmp.path(), &device);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let kind = std::fs::metadata(&device).unwrap().file_type();
    assert!(kind.is_char_device(), "{device:?} was replaced");
    assert!(leftovers(device.parent().unwrap()).is_empty() || !made);
}

#[cfg(unix)]
#[test]
fn solve_reads_its_points_from_a_fifo() {
    let tmp = common::temp_dir("points-fifo");
    let file = tmp.path().join("points.npy");
    write_points_npy(
        &file,
        &Default::default(),
        &[DVec3::new(0.0, 0.0, 3.0), DVec3::new(0.0, 0.0, -3.0)],
    )
    .unwrap();
    let fifo = tmp.path().join("points.fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let writer = {
        let (file, fifo) = (file.clone(), fifo.clone());
        std::thread::spawn(move || std::fs::write(fifo, std::fs::read(file).unwrap()).unwrap())
    };
    let out = tmp.path().join("o.npz");
    let run = alhazen()
        .args(["solve", "--light", "0,0,5", "--backend", "cpu", "--points"])
        .arg(&fifo)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    writer.join().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(is_npz_with_two_receivers(
        &std::fs::read(&out).unwrap(),
        tmp.path()
    ));
}

#[cfg(unix)]
#[test]
fn solve_writes_into_a_fifo_and_to_stdout() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = common::temp_dir("fifo");
    let fifo = tmp.path().join("results.fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let run = solve_to(tmp.path(), &fifo);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let bytes = reader.join().unwrap();
    assert!(is_npz_with_two_receivers(&bytes, tmp.path()));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    // `-` and /dev/stdout are stdout; the summary line then goes to stderr.
    for stdout in ["-", "/dev/stdout"] {
        let run = solve_to(tmp.path(), Path::new(stdout));
        assert!(run.status.success(), "{stdout}");
        assert!(
            is_npz_with_two_receivers(&run.stdout, tmp.path()),
            "{stdout}"
        );
        assert!(String::from_utf8_lossy(&run.stderr).contains("2 receivers"));
    }
}

#[cfg(unix)]
#[test]
fn solve_through_a_symbolic_link_replaces_its_target_and_keeps_the_link() {
    let tmp = common::temp_dir("symlink");
    let target = tmp.path().join("results.npz");
    std::fs::write(&target, b"old").unwrap();
    let link = tmp.path().join("link.npz");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let run = solve_to(tmp.path(), &link);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(is_npz_with_two_receivers(
        &std::fs::read(&target).unwrap(),
        tmp.path()
    ));
}

#[cfg(unix)]
#[test]
fn a_solve_killed_mid_write_leaves_a_temporary_file_that_the_next_solve_sweeps() {
    let tmp = common::temp_dir("solve-sigkill");
    let out_dir = tmp.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let out = out_dir.join("results.npz");
    // Long enough to be caught mid-write (seconds in a debug build).
    let points = tmp.path().join("many.npy");
    let many = vec![DVec3::new(0.0, 0.0, 3.0); 1_000_000];
    write_points_npy(&points, &Default::default(), &many).unwrap();
    let mut child = alhazen()
        .args(["solve", "--light", "0,0,5", "--backend", "cpu", "--points"])
        .arg(&points)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while leftovers(&out_dir).is_empty() {
        if Instant::now() > deadline || child.try_wait().unwrap().is_some() {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the solve ended before its output was seen");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    signal(&child, "KILL");
    child.wait().unwrap();
    let left = leftovers(&out_dir);
    assert_eq!(left.len(), 1, "{left:?}");
    assert!(left[0].starts_with(".results.npz.alhazen-tmp-"), "{left:?}");
    assert!(!out.exists());
    // The next solve into that directory removes it.
    let run = solve_to(tmp.path(), &out);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(is_npz_with_two_receivers(
        &std::fs::read(&out).unwrap(),
        tmp.path()
    ));
    assert!(leftovers(&out_dir).is_empty(), "{:?}", leftovers(&out_dir));
}

#[test]
fn a_commit_that_fails_halfway_puts_the_earlier_outputs_back() {
    let tmp = common::temp_dir("commit-fails");
    let out = tmp.path().join("out");
    good_render(tmp.path(), &out);
    // An output's name taken by a non-empty directory: its rename fails
    // after the files before it have been moved.
    let blocked = out.join("wall.mask.png");
    std::fs::remove_file(&blocked).unwrap();
    std::fs::create_dir(&blocked).unwrap();
    std::fs::write(blocked.join("mine.txt"), b"mine").unwrap();
    let before = snapshot(&out);
    let scene = scene(tmp.path(), "probes.npy", 128);
    let run = render_npz(&scene, &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("wall.mask.png"), "{stderr}");
    assert!(!stderr.contains("staging"), "{stderr}");
    assert_eq!(snapshot(&out), before);
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}
