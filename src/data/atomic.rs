//! Atomic file replacement: readers (and a crash mid-save) see either the old
//! file or the complete new one, never a truncated mix.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes temp files of concurrent saves within one process; the pid
/// in the name distinguishes processes.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// How many symlinks [`atomic_write`] follows before it gives up (the kernel's own limit is 40).
const MAX_SYMLINKS: usize = 40;

/// Writes `bytes` to `path` atomically: a temp file in the same directory (so
/// the rename never crosses filesystems), fsync, then rename over the target.
/// An existing target's permissions are carried over. On error the temp file
/// is removed and the target is untouched.
///
/// The one rule for every output path of SteerTune:
/// - a path that does not exist, or a regular file, is written by temp file + rename;
/// - a symlink is followed (up to 40 levels) to its target, which is then replaced (or created)
///   atomically, so the link itself stays a link;
/// - a directory, device, FIFO or socket is refused with one sentence and left as it is (a rename
///   over `/dev/null` would replace the device node with a regular file).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let target = output_target(path)?;
    let name = target.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"))?;
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let (tmp_path, file) = create_temp(dir, &name.to_string_lossy())?;
    let result = fill_and_rename(file, &tmp_path, &target, bytes);
    if result.is_err() {
        let _ = fs::remove_file(&tmp_path);
    }
    result?;
    sync_dir(dir);
    Ok(())
}

/// Fills the folder `dir` as one set: `fill` writes into a fresh staging folder beside it, and
/// only when it succeeded does the set take `dir`'s place (the old folder is renamed away, the new
/// one renamed in, the old one removed). A failure leaves `dir` as it was. An existing `dir` may
/// hold only files `ours` says this writer makes (so no earlier run's file survives beside a new
/// set, and no file of the user's is removed); anything else is refused before writing, naming
/// it. A symlink is never replaced.
pub fn replace_folder<T>(dir: &Path, ours: impl Fn(&Path) -> bool, fill: impl FnOnce(&Path) -> Result<T, String>) -> Result<T, String> {
    let shown = dir.display();
    if fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(format!("{shown}: is a symbolic link; give the folder itself (a link is never replaced)"));
    }
    let existing = match fs::metadata(dir) {
        Ok(m) if !m.is_dir() => return Err(format!("{shown}: exists and is not a folder")),
        Ok(_) => true,
        Err(_) => false,
    };
    if existing {
        let entries = fs::read_dir(dir).map_err(|e| format!("{shown}: cannot read the folder: {e}"))?;
        let foreign: Vec<String> = entries
            .filter_map(|e| e.ok())
            .filter(|e| !(e.file_type().is_ok_and(|t| t.is_file()) && ours(&e.path())))
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        if !foreign.is_empty() {
            return Err(format!(
                "{shown}: holds files this command does not write ({}); give a new or empty folder, nothing was written",
                crate::data::csv_text::capped_list(foreign.into_iter(), ", ")
            ));
        }
    }
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    fs::create_dir_all(parent).map_err(|e| format!("{}: cannot create the folder: {e}", parent.display()))?;
    let name = dir.file_name().map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let tag = format!("{}-{}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed));
    let staging = parent.join(format!(".{name}.new-{tag}"));
    let old = parent.join(format!(".{name}.old-{tag}"));
    fs::create_dir(&staging).map_err(|e| format!("{}: cannot create a staging folder: {e}", staging.display()))?;
    let out = match fill(&staging) {
        Ok(v) => v,
        Err(e) => {
            let _ = fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    if existing {
        fs::rename(dir, &old).map_err(|e| {
            let _ = fs::remove_dir_all(&staging);
            format!("{shown}: cannot move the earlier set aside: {e}")
        })?;
    }
    if let Err(e) = fs::rename(&staging, dir) {
        if existing {
            let _ = fs::rename(&old, dir);
        }
        let _ = fs::remove_dir_all(&staging);
        return Err(format!("{shown}: cannot put the new set in place: {e}"));
    }
    if existing {
        let _ = fs::remove_dir_all(&old);
    }
    sync_dir(parent);
    Ok(out)
}

/// The file [`atomic_write`] replaces for `path`: `path` itself when it is a regular file or does
/// not exist, the final target of a chain of symlinks, or an error for anything that is not a
/// regular file.
pub fn output_target(path: &Path) -> io::Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..=MAX_SYMLINKS {
        let meta = match fs::symlink_metadata(&current) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(current),
            Err(e) => return Err(e),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let link = fs::read_link(&current)?;
            current = if link.is_absolute() {
                link
            } else {
                match current.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p.join(link),
                    _ => link,
                }
            };
            continue;
        }
        if kind.is_file() {
            return Ok(current);
        }
        let what = if kind.is_dir() { "a directory" } else { special_kind(&kind) };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {what}, not a regular file; SteerTune writes only regular files or new paths and leaves it untouched"),
        ));
    }
    Err(io::Error::new(io::ErrorKind::InvalidInput, format!("it is a chain of more than {MAX_SYMLINKS} symlinks")))
}

#[cfg(unix)]
fn special_kind(kind: &fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if kind.is_char_device() {
        "a character device"
    } else if kind.is_block_device() {
        "a block device"
    } else if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

#[cfg(not(unix))]
fn special_kind(_: &fs::FileType) -> &'static str {
    "a special file"
}

fn create_temp(dir: &Path, name: &str) -> io::Result<(PathBuf, File)> {
    let pid = std::process::id();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        // Leading dot keeps the temp file out of casual directory listings.
        let tmp = dir.join(format!(".{name}.{pid}.{n}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((tmp, file)),
            // Left over by a crashed process that had our pid: try the next number.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

fn fill_and_rename(mut file: File, tmp: &Path, target: &Path, bytes: &[u8]) -> io::Result<()> {
    file.write_all(bytes)?;
    if let Ok(meta) = fs::metadata(target) {
        file.set_permissions(meta.permissions())?;
    }
    // Data must be on disk before the rename makes it visible, or a crash
    // could leave a complete-looking but empty file.
    file.sync_all()?;
    drop(file);
    fs::rename(tmp, target)
}

/// Makes the rename itself durable on Unix. Best effort: some filesystems
/// refuse to fsync directories, and the new content is already complete.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn creates_then_replaces_leaving_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.csv");
        atomic_write(&path, b"first").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"first");
        atomic_write(&path, b"second, longer content").unwrap();
        atomic_write(&path, b"3").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"3");
        assert_eq!(entries(dir.path()), ["run.csv"]);
    }

    #[cfg(unix)]
    #[test]
    fn keeps_the_targets_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        fs::write(&path, b"old").unwrap();
        fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
        atomic_write(&path, b"new").unwrap();
        assert_eq!(fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o640);
    }

    #[test]
    fn failure_leaves_target_and_directory_clean() {
        let dir = tempfile::tempdir().unwrap();
        assert!(atomic_write(&dir.path().join("no/such/dir/x.csv"), b"x").is_err());
        // Renaming a file over a directory fails after the temp file exists.
        let sub = dir.path().join("taken");
        fs::create_dir(&sub).unwrap();
        fs::write(sub.join("keep"), b"k").unwrap();
        assert!(atomic_write(&sub, b"x").is_err());
        assert_eq!(entries(dir.path()), ["taken"]);
        assert!(atomic_write(Path::new("/"), b"x").is_err(), "no file name");
    }

    #[cfg(unix)]
    #[test]
    fn a_device_node_is_refused_and_stays_a_device() {
        use std::os::unix::fs::FileTypeExt;
        let dev = Path::new("/dev/null");
        if !fs::metadata(dev).is_ok_and(|m| m.file_type().is_char_device()) {
            return; // no /dev/null on this machine
        }
        let e = atomic_write(dev, b"x").unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        assert!(fs::metadata(dev).unwrap().file_type().is_char_device(), "/dev/null is still a character device");
        // Through a symlink as well.
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("out.csv");
        std::os::unix::fs::symlink(dev, &link).unwrap();
        assert!(atomic_write(&link, b"x").unwrap_err().to_string().contains("character device"));
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(entries(dir.path()), ["out.csv"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            return; // no mkfifo
        }
        let e = atomic_write(&fifo, b"x").unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_is_kept_and_its_target_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let real_dir = dir.path().join("real");
        fs::create_dir(&real_dir).unwrap();
        let target = real_dir.join("run.csv");
        fs::write(&target, b"old").unwrap();
        // A relative link, through a second link.
        let link1 = dir.path().join("link1.csv");
        std::os::unix::fs::symlink("real/run.csv", &link1).unwrap();
        let link2 = dir.path().join("link2.csv");
        std::os::unix::fs::symlink(&link1, &link2).unwrap();
        atomic_write(&link2, b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        for l in [&link1, &link2] {
            assert!(fs::symlink_metadata(l).unwrap().file_type().is_symlink(), "{} is still a symlink", l.display());
        }
        assert_eq!(entries(&real_dir), ["run.csv"]);
        // A dangling link: its target is created, the link stays.
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink("real/new.csv", &dangling).unwrap();
        atomic_write(&dangling, b"made").unwrap();
        assert_eq!(fs::read(real_dir.join("new.csv")).unwrap(), b"made");
        assert!(fs::symlink_metadata(&dangling).unwrap().file_type().is_symlink());
        // A link cycle is an error, not a hang.
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        std::os::unix::fs::symlink(&b, &a).unwrap();
        std::os::unix::fs::symlink(&a, &b).unwrap();
        assert!(atomic_write(&a, b"x").unwrap_err().to_string().contains("symlinks"));
    }

    #[test]
    fn concurrent_writers_never_mix_contents() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shared.csv");
        let contents: Vec<Vec<u8>> = (0..8u8).map(|i| vec![b'a' + i; 64 * 1024]).collect();
        std::thread::scope(|s| {
            for c in &contents {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..5 {
                        atomic_write(path, c).unwrap();
                    }
                });
            }
        });
        let got = fs::read(&path).unwrap();
        assert!(contents.contains(&got));
        assert_eq!(entries(dir.path()), ["shared.csv"]);
    }
}
