//! Outputs that are not plain files: symbolic links, named pipes, devices, standard output,
//! read-only places, full disks, directories and one file named twice. Each keeps what is on
//! disk, ends with a clear error where it cannot write, and leaves no temporary file behind.
//! Tests that need root (mknod, mount) say why they are skipped otherwise.

mod common;

use common::{jungck, scratch, stderr};
use std::fs;
use std::os::unix::fs::{FileTypeExt, symlink};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A Julia render of `w`×`h` pixels, quiet, then `extra`.
fn julia_args<'a>(w: &'a str, h: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "julia",
        "--center",
        "0",
        "--radius",
        "1.5",
        "--width",
        w,
        "--height",
        h,
        "--max-iter",
        "60",
        "-q",
    ];
    a.extend_from_slice(extra);
    a
}

/// A small, fast render with `extra` options.
fn render(extra: &[&str]) -> Output {
    jungck(&julia_args("48", "32", extra))
}

/// The PNG and counts of the small render, written to plain files.
fn reference(d: &Path) -> (Vec<u8>, Vec<u8>) {
    let (png, npy) = (d.join("ref.png"), d.join("ref.npy"));
    let o = render(&["--out", s(&png), "--counts", s(&npy)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = (fs::read(&png).unwrap(), fs::read(&npy).unwrap());
    fs::remove_file(png).unwrap();
    fs::remove_file(npy).unwrap();
    r
}

fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Whether `p` itself (not what a link points to) is a character device.
fn is_device(p: impl AsRef<Path>) -> bool {
    fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_char_device())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// A tmpfs mounted at a fresh directory for the life of the value (root only).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, options: &str) -> Option<Tmpfs> {
        fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs", s(at)])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|st| st.success());
        ok.then(|| Tmpfs(at.to_path_buf()))
    }

    fn remount(&self, options: &str) -> bool {
        Command::new("mount")
            .args(["-o", &format!("remount,{options}"), s(&self.0)])
            .status()
            .is_ok_and(|st| st.success())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn symbolic_links_are_written_through_and_stay_links() {
    let d = scratch("links");
    let (png, npy) = reference(&d);
    fs::create_dir(d.join("web")).unwrap();
    fs::write(d.join("web/set.png"), b"old").unwrap();
    symlink("web/set.png", d.join("set.png")).unwrap();
    // A dangling link: its target is created.
    symlink("web/set.npy", d.join("set.npy")).unwrap();
    let o = render(&[
        "--out",
        s(&d.join("set.png")),
        "--counts",
        s(&d.join("set.npy")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["set.png", "set.npy"] {
        let m = fs::symlink_metadata(d.join(name)).unwrap();
        assert!(m.file_type().is_symlink(), "{name} is still a link");
    }
    assert_eq!(fs::read(d.join("web/set.png")).unwrap(), png);
    assert_eq!(fs::read(d.join("web/set.npy")).unwrap(), npy);
    assert_eq!(names(&d.join("web")), ["set.npy", "set.png"]);
    // The text outputs of the other commands go through the same writer.
    symlink("web/orbit.txt", d.join("orbit.txt")).unwrap();
    let o = jungck(&["orbit", "--out", s(&d.join("orbit.txt"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        fs::read_to_string(d.join("web/orbit.txt"))
            .unwrap()
            .contains("x_k")
    );
    assert!(
        fs::symlink_metadata(d.join("orbit.txt"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_named_pipe_is_streamed_to_its_reader() {
    let d = scratch("fifo");
    let (png, _) = reference(&d);
    let fifo = d.join("pipe.png");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|st| st.success()) {
        eprintln!("skipped: mkfifo is not available");
        return;
    }
    let reader = {
        let f = fifo.clone();
        std::thread::spawn(move || fs::read(f).unwrap())
    };
    let o = render(&["--out", s(&fifo)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(reader.join().unwrap(), png, "the reader gets the PNG");
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(
        names(&d),
        ["pipe.png"],
        "no checkpoint or temporary beside it"
    );
    // A stream cannot be resumed: there is no checkpoint beside it.
    let o = render(&["--out", s(&fifo), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume needs --out to name a file"));
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn devices_are_written_in_place_and_a_full_one_is_an_error() {
    let d = scratch("devices");
    let o = render(&["--out", "/dev/null", "--counts", "/dev/null"]);
    assert_eq!(o.status.code(), Some(2), "one device named twice");
    let o = render(&["--out", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(is_device("/dev/null"));
    for args in [
        vec!["--out", "/dev/full"],
        vec!["--out", s(&d.join("a.png")), "--counts", "/dev/full"],
        vec!["--out", s(&d.join("a.png")), "--save-params", "/dev/full"],
    ] {
        let o = render(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("no space left"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
        assert!(is_device("/dev/full"));
    }
    for cmd in [
        vec!["orbit", "--out", "/dev/full"],
        vec!["orbit", "--out", s(&d.join("t.txt")), "--plot", "/dev/full"],
        vec!["fixed-points", "--out", "/dev/full"],
    ] {
        let o = jungck(&cmd);
        assert_eq!(o.status.code(), Some(1), "{cmd:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("no space left"), "{}", stderr(&o));
    }
    if !is_root() {
        eprintln!("skipped the mknod part: creating a device node needs root");
        fs::remove_dir_all(&d).unwrap();
        return;
    }
    // A character device made here (1,3 is /dev/null): still a device afterwards.
    let dev = d.join("null-device");
    let made = Command::new("mknod")
        .args([s(&dev), "c", "1", "3"])
        .status();
    if made.is_ok_and(|st| st.success()) {
        let o = render(&["--out", s(&dev), "--counts", s(&d.join("c.npy"))]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(is_device(&dev));
        // And one that is full (1,7 is /dev/full), behind a symbolic link.
        let full = d.join("full-device");
        assert!(
            Command::new("mknod")
                .args([s(&full), "c", "1", "7"])
                .status()
                .unwrap()
                .success()
        );
        symlink(&full, d.join("link-to-full")).unwrap();
        let o = render(&["--out", s(&d.join("link-to-full"))]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains("no space left"), "{}", stderr(&o));
        assert!(is_device(&full));
    } else {
        eprintln!("skipped the mknod part: mknod failed (no CAP_MKNOD in this container)");
    }
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn standard_output_takes_one_output_at_a_time() {
    let d = scratch("stdout");
    let (png, npy) = reference(&d);
    let o = render(&["--out", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, png, "the PNG on standard output");
    let o = render(&["--out", s(&d.join("a.png")), "--counts", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, npy, "the counts on standard output");
    assert_eq!(fs::read(d.join("a.png")).unwrap(), png);
    let o = render(&["--out", s(&d.join("b.png")), "--save-params", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("plane = \"julia\""));
    let refused: &[&[&str]] = &[
        &["--out", "-", "--counts", "-"],
        &["--out", "-", "--save-params", "-"],
        &["--out", "-", "--check-mpfr", "4"],
        &["--out", "-", "--resume"],
    ];
    for args in refused {
        let o = render(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{args:?}: nothing written");
        let e = stderr(&o);
        assert!(
            e.contains("standard output") || e.contains("--resume needs"),
            "{args:?}: {e}"
        );
    }
    // A reader that stops early ends the run quietly, as for the text outputs.
    let c_png = d.join("c.png");
    let mut child = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(julia_args(
            "400",
            "300",
            &["--counts", "-", "--out", s(&c_png)],
        ))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut head = [0u8; 100];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut head).unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(head.starts_with(b"\x93NUMPY"));
    let png_beside = fs::read(d.join("c.png")).unwrap();
    assert!(
        png_beside.starts_with(b"\x89PNG"),
        "the other output is written"
    );
    assert!(!stderr(&o).contains("panicked"));
    // orbit prints its table on standard output unless --out names a file.
    let o = jungck(&["orbit", "--plot", "-"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("both go to standard output"));
    let o = jungck(&["orbit", "--out", s(&d.join("t.txt")), "--plot", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.starts_with(b"\x89PNG"));
    let o = jungck(&["fixed-points", "--out", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("p1"));
    assert!(!names(&d).iter().any(|n| n.contains("tmp")));
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn one_file_named_twice_is_refused_before_anything_is_written() {
    let d = scratch("twice");
    let a = d.join("a.png");
    fs::write(&a, b"precious").unwrap();
    fs::create_dir(d.join("sub")).unwrap();
    symlink("a.png", d.join("alias.png")).unwrap();
    let same = [
        s(&a).to_string(),
        s(&d.join("sub/../a.png")).to_string(),
        s(&d.join("alias.png")).to_string(),
    ];
    for other in &same {
        for flag in ["--counts", "--save-params"] {
            let o = render(&["--out", s(&a), flag, other]);
            assert_eq!(o.status.code(), Some(2), "{flag} {other}: {}", stderr(&o));
            assert!(
                stderr(&o).contains(&format!("--out and {flag} both write")),
                "{}",
                stderr(&o)
            );
            assert_eq!(fs::read(&a).unwrap(), b"precious");
        }
    }
    let o = jungck(&["orbit", "--out", s(&a), "--plot", s(&d.join("alias.png"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(fs::read(&a).unwrap(), b"precious");
    // A directory, a missing directory, a read-only file: refused, untouched.
    let ro = d.join("ro.png");
    fs::write(&ro, b"keep").unwrap();
    let mut perm = fs::metadata(&ro).unwrap().permissions();
    perm.set_readonly(true);
    fs::set_permissions(&ro, perm).unwrap();
    for (path, words) in [
        (d.join("sub"), "it is a directory"),
        (d.join("missing/x.png"), "does not exist"),
        (ro.clone(), "read-only"),
    ] {
        let o = render(&["--out", s(&path)]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(words), "{}", stderr(&o));
    }
    assert_eq!(fs::read(&ro).unwrap(), b"keep");
    assert_eq!(names(&d), ["a.png", "alias.png", "ro.png", "sub"]);
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_read_only_directory_is_refused_up_front() {
    let d = scratch("rodir");
    let place = d.join("place");
    if !is_root() {
        // Without root, permissions are enough.
        use std::os::unix::fs::PermissionsExt;
        fs::create_dir(&place).unwrap();
        fs::write(place.join("keep.png"), b"precious").unwrap();
        fs::set_permissions(&place, fs::Permissions::from_mode(0o555)).unwrap();
    } else {
        // Root writes through permissions: a read-only mount is the real thing.
        let Some(fs_) = Tmpfs::mount(&place, "size=1m") else {
            eprintln!("skipped: mounting a tmpfs failed (no CAP_SYS_ADMIN in this container)");
            return;
        };
        fs::write(place.join("keep.png"), b"precious").unwrap();
        assert!(fs_.remount("ro"), "remount read-only");
        run_read_only_checks(&place);
        drop(fs_);
        fs::remove_dir_all(&d).unwrap();
        return;
    }
    run_read_only_checks(&place);
    use std::os::unix::fs::PermissionsExt;
    fs::set_permissions(&place, fs::Permissions::from_mode(0o755)).unwrap();
    fs::remove_dir_all(&d).unwrap();
}

fn run_read_only_checks(place: &Path) {
    for args in [
        vec!["--out", s(&place.join("keep.png"))],
        vec!["--out", s(&place.join("new.png"))],
    ] {
        let o = render(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("read-only") || e.contains("permission denied"),
            "{e}"
        );
    }
    let o = jungck(&["fixed-points", "--out", s(&place.join("fp.txt"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(fs::read(place.join("keep.png")).unwrap(), b"precious");
    assert_eq!(names(place), ["keep.png"]);
}

#[test]
fn a_disk_that_fills_mid_write_keeps_the_old_file_and_no_temporary() {
    if !is_root() {
        eprintln!("skipped: mounting a small tmpfs needs root");
        return;
    }
    let d = scratch("full");
    let place = d.join("small");
    // 64 KiB: room for the old files and the probe, not for 480 KB of counts.
    let Some(fs_) = Tmpfs::mount(&place, "size=64k") else {
        eprintln!("skipped: mounting a tmpfs failed (no CAP_SYS_ADMIN in this container)");
        return;
    };
    let (png, npy) = (place.join("big.png"), place.join("big.npy"));
    fs::write(&png, b"old image").unwrap();
    fs::write(&npy, b"old counts").unwrap();
    let o = jungck(&julia_args(
        "400",
        "300",
        &["--out", s(&png), "--counts", s(&npy)],
    ));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no space left"), "{}", stderr(&o));
    assert_eq!(fs::read(&png).unwrap(), b"old image");
    assert_eq!(fs::read(&npy).unwrap(), b"old counts");
    assert_eq!(names(&place), ["big.npy", "big.png"], "no temporary left");
    drop(fs_);
    fs::remove_dir_all(&d).unwrap();
}
