//! The one writer of every output: nothing already on disk is lost, whatever the path names.
//!
//! A path resolves to a [`Destination`]:
//! - `-` is standard output;
//! - a regular file, or a name that does not exist yet, is written to a temporary file beside it
//!   (created exclusively, with the old file's permissions), flushed, synced and renamed over it
//!   only when complete, so a failing or interrupted write leaves the old file byte-identical
//!   and no temporary behind. A symbolic link is followed: its target is replaced and the link
//!   stays a link (a dangling link creates its target);
//! - anything else that can be opened for writing (a character or block device, a named pipe)
//!   is written in place, streaming: never renamed over, so `/dev/null` stays a device;
//! - a directory, a socket, a read-only file or a missing directory is refused.
//!
//! [`check_writable`] resolves a path and, for files, creates and removes a temporary beside
//! the target, so that a read-only directory or file system is reported before a long
//! computation rather than after it.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The path that means standard output.
pub const STDOUT_PATH: &str = "-";

/// Symbolic links followed before giving up (the kernel's own limit).
const MAX_LINKS: usize = 40;

/// An output that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {}: directory {} does not exist", shown(path), dir.display())]
    NoDirectory { path: PathBuf, dir: PathBuf },
    #[error("cannot write {}: it is a directory", shown(path))]
    IsDirectory { path: PathBuf },
    #[error("cannot write {}: it is a socket", shown(path))]
    IsSocket { path: PathBuf },
    #[error(
        "cannot write {}: the file is read-only (make it writable or choose another name)",
        shown(path)
    )]
    ReadOnly { path: PathBuf },
    #[error(
        "cannot write {}: more than {MAX_LINKS} symbolic links to follow",
        shown(path)
    )]
    TooManyLinks { path: PathBuf },
    #[error("cannot write {}: {}", shown(path), reason(source))]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("cannot encode {}: {message}", shown(path))]
    Encode { path: PathBuf, message: String },
}

impl OutputError {
    /// The reader of standard output went away before the output was complete
    /// (`jungck … --out - | head -c 100`): like a Unix filter, the program then ends quietly.
    pub fn is_closed_stdout(&self) -> bool {
        matches!(self, OutputError::Io { path, source }
            if is_stdout(path) && source.kind() == io::ErrorKind::BrokenPipe)
    }
}

/// `path` as messages show it: `-` is "standard output".
fn shown(path: &Path) -> String {
    if is_stdout(path) {
        "standard output".into()
    } else {
        path.display().to_string()
    }
}

/// An I/O error in words that say what to change, without the OS error number.
fn reason(e: &io::Error) -> String {
    use io::ErrorKind as K;
    match e.kind() {
        K::StorageFull => "no space left on the device".into(),
        K::QuotaExceeded => "the disk quota is exceeded".into(),
        K::FileTooLarge => "the file is larger than the file system or a size limit allows".into(),
        K::PermissionDenied => "permission denied".into(),
        K::ReadOnlyFilesystem => "the file system is read-only".into(),
        K::BrokenPipe => "the reader of the pipe closed it before the output was complete".into(),
        K::NotADirectory => "a component of the path is not a directory".into(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}

/// Whether `path` is `-`, standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == STDOUT_PATH
}

/// Where the bytes written to a path end up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// Standard output (the path `-`).
    Stdout,
    /// A regular file (existing or not), replaced atomically. `target` is the path with every
    /// symbolic link resolved, so the temporary file is created beside the file itself.
    File { target: PathBuf },
    /// A device or a named pipe, written in place.
    Stream { path: PathBuf },
}

impl Destination {
    /// Resolves `path` without writing anything.
    pub fn resolve(path: &Path) -> Result<Destination, OutputError> {
        if is_stdout(path) {
            return Ok(Destination::Stdout);
        }
        let io_err = |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        };
        match fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(OutputError::IsDirectory {
                path: path.to_path_buf(),
            }),
            Ok(m) if m.is_file() => {
                if m.permissions().readonly() {
                    return Err(OutputError::ReadOnly {
                        path: path.to_path_buf(),
                    });
                }
                let target = fs::canonicalize(path).map_err(io_err)?;
                Ok(Destination::File { target })
            }
            Ok(m) if is_socket(&m) => Err(OutputError::IsSocket {
                path: path.to_path_buf(),
            }),
            Ok(_) => Ok(Destination::Stream {
                path: path.to_path_buf(),
            }),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                // A new file, possibly at the end of a dangling link: it is created there.
                let target = follow_links(path)?;
                let dir = parent_dir(&target);
                if !dir.is_dir() {
                    return Err(OutputError::NoDirectory {
                        path: path.to_path_buf(),
                        dir,
                    });
                }
                let name = target.file_name().ok_or_else(|| OutputError::IsDirectory {
                    path: path.to_path_buf(),
                })?;
                let dir = fs::canonicalize(&dir).map_err(io_err)?;
                Ok(Destination::File {
                    target: dir.join(name),
                })
            }
            Err(e) => Err(io_err(e)),
        }
    }

    /// A key equal for two destinations that would write the same place (after links,
    /// `.` and `..`): two outputs of one command must not.
    pub fn identity(&self) -> PathBuf {
        match self {
            Destination::Stdout => PathBuf::from(STDOUT_PATH),
            Destination::File { target } => target.clone(),
            Destination::Stream { path } => fs::canonicalize(path).unwrap_or_else(|_| path.clone()),
        }
    }

    /// Whether the output can be replaced atomically (and so also kept beside, e.g. a
    /// checkpoint): only regular files.
    pub fn is_file(&self) -> bool {
        matches!(self, Destination::File { .. })
    }
}

#[cfg(unix)]
fn is_socket(m: &fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    m.file_type().is_socket()
}

#[cfg(not(unix))]
fn is_socket(_: &fs::Metadata) -> bool {
    false
}

/// The path a chain of symbolic links ends at (the path itself when it is not a link).
fn follow_links(path: &Path) -> Result<PathBuf, OutputError> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = fs::read_link(&p).map_err(|source| OutputError::Io {
                    path: path.to_path_buf(),
                    source,
                })?;
                p = if to.is_absolute() {
                    to
                } else {
                    parent_dir(&p).join(to)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(OutputError::TooManyLinks {
        path: path.to_path_buf(),
    })
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A fresh temporary file beside `target`, created exclusively (an existing file of the same
/// name is never touched).
fn create_temporary(target: &Path) -> io::Result<(PathBuf, File)> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let dir = parent_dir(target);
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    loop {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.tmp-{}-{k}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Checks, before any work is done, that `path` could be written: it resolves (directory
/// exists, not a directory, a socket or a read-only file), and for files a temporary can be
/// created beside the target (the directory and file system are writable).
pub fn check_writable(path: &Path) -> Result<Destination, OutputError> {
    let dest = Destination::resolve(path)?;
    if let Destination::File { target } = &dest {
        let (tmp, file) = create_temporary(target).map_err(|source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        drop(file);
        let _ = fs::remove_file(tmp);
    }
    Ok(dest)
}

/// Writes `path` through its [`Destination`]: `write` fills a buffered writer that goes to
/// standard output, to the device or pipe, or to a temporary file renamed over the target.
/// On any error the temporary file is removed and an existing file is untouched.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let io_err = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    match Destination::resolve(path)? {
        Destination::Stdout => {
            let mut w = BufWriter::new(io::stdout().lock());
            write(&mut w).and_then(|()| w.flush()).map_err(io_err)
        }
        Destination::Stream { path: p } => {
            let file = OpenOptions::new().write(true).open(&p).map_err(io_err)?;
            let mut w = BufWriter::new(file);
            write(&mut w).and_then(|()| w.flush()).map_err(io_err)
        }
        Destination::File { target } => replace_file(&target, write).map_err(io_err),
    }
}

/// The temporary-and-rename write of a regular file at `target` (links already resolved).
fn replace_file<F>(target: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let (tmp, file) = create_temporary(target)?;
    let result = (|| {
        if let Ok(m) = fs::metadata(target) {
            file.set_permissions(m.permissions())?;
        }
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, target)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    } else if let Ok(dir) = File::open(parent_dir(target)) {
        // The rename itself reaches the disk with the directory.
        let _ = dir.sync_all();
    }
    result
}

/// Writes `bytes` to `path` ([`write_atomic`]).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("jungck-output-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file_and_no_temporary() {
        let d = scratch_dir("fail");
        let p = d.join("out.txt");
        fs::write(&p, b"precious").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("interrupted"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"precious");
        assert_eq!(names(&d), ["out.txt"], "no temporary left behind");
        write_bytes_atomic(&p, b"new").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn missing_directories_and_directories_are_reported_up_front() {
        let e = check_writable(Path::new("/nonexistent/x.png")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent"), "{e}");
        let d = scratch_dir("dir");
        assert!(matches!(
            check_writable(&d),
            Err(OutputError::IsDirectory { .. })
        ));
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_are_written_through_and_stay_links() {
        use std::os::unix::fs::{PermissionsExt, symlink};
        let d = scratch_dir("link");
        fs::create_dir(d.join("shared")).unwrap();
        let target = d.join("shared/image.png");
        fs::write(&target, b"old").unwrap();
        fs::set_permissions(&target, fs::Permissions::from_mode(0o640)).unwrap();
        // A relative link, and a link to that link.
        symlink("shared/image.png", d.join("link.png")).unwrap();
        symlink(d.join("link.png"), d.join("link2.png")).unwrap();
        write_bytes_atomic(&d.join("link2.png"), b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        assert!(
            fs::symlink_metadata(d.join("link.png"))
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert!(
            fs::symlink_metadata(d.join("link2.png"))
                .unwrap()
                .file_type()
                .is_symlink()
        );
        let mode = fs::metadata(&target).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640, "the file keeps its permissions");
        assert_eq!(names(&d.join("shared")), ["image.png"]);
        // A dangling link creates its target.
        symlink("shared/new.png", d.join("dangling.png")).unwrap();
        write_bytes_atomic(&d.join("dangling.png"), b"fresh").unwrap();
        assert_eq!(fs::read(d.join("shared/new.png")).unwrap(), b"fresh");
        // A link into a missing directory names that directory.
        symlink("gone/x.png", d.join("nowhere.png")).unwrap();
        let e = check_writable(&d.join("nowhere.png")).unwrap_err();
        assert!(matches!(e, OutputError::NoDirectory { .. }), "{e}");
        // A loop of links is an error, not a hang.
        symlink("loop-b", d.join("loop-a")).unwrap();
        symlink("loop-a", d.join("loop-b")).unwrap();
        assert!(write_bytes_atomic(&d.join("loop-a"), b"x").is_err());
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn read_only_files_are_refused_and_kept() {
        use std::os::unix::fs::PermissionsExt;
        let d = scratch_dir("ro");
        let p = d.join("keep.png");
        fs::write(&p, b"precious").unwrap();
        fs::set_permissions(&p, fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_bytes_atomic(&p, b"new").unwrap_err();
        assert!(e.to_string().contains("read-only"), "{e}");
        assert_eq!(fs::read(&p).unwrap(), b"precious");
        fs::set_permissions(&p, fs::Permissions::from_mode(0o644)).unwrap();
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn devices_are_written_in_place_and_report_a_full_disk() {
        let null = Path::new("/dev/null");
        assert_eq!(
            Destination::resolve(null).unwrap(),
            Destination::Stream {
                path: null.to_path_buf()
            }
        );
        write_bytes_atomic(null, b"gone").unwrap();
        assert!(!fs::symlink_metadata(null).unwrap().is_file());
        let e = write_bytes_atomic(Path::new("/dev/full"), &[7u8; 100_000]).unwrap_err();
        assert!(e.to_string().contains("no space left"), "{e}");
        assert!(!fs::symlink_metadata("/dev/full").unwrap().is_file());
    }

    #[cfg(unix)]
    #[test]
    fn named_pipes_are_streamed_to_their_reader() {
        let d = scratch_dir("fifo");
        let p = d.join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&p).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("skipped: mkfifo is not available");
            return;
        }
        let reader = {
            let p = p.clone();
            std::thread::spawn(move || fs::read(p).unwrap())
        };
        let payload: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        write_bytes_atomic(&p, &payload).unwrap();
        assert_eq!(reader.join().unwrap(), payload);
        assert!(!fs::symlink_metadata(&p).unwrap().is_file(), "still a pipe");
        assert_eq!(names(&d), ["pipe"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn identities_see_through_dots() {
        let d = scratch_dir("same");
        fs::create_dir(d.join("sub")).unwrap();
        let a = Destination::resolve(&d.join("a.png")).unwrap();
        let b = Destination::resolve(&d.join("sub/../a.png")).unwrap();
        assert_eq!(a.identity(), b.identity());
        let c = Destination::resolve(&d.join("b.png")).unwrap();
        assert_ne!(a.identity(), c.identity());
        assert_eq!(
            Destination::resolve(Path::new("-")).unwrap(),
            Destination::Stdout
        );
        fs::remove_dir_all(&d).unwrap();
    }
}
