//! What is a recording on disk: the one list of extensions every reader of folders uses (the
//! window's open dialog, drag and drop and folder walk, `report DIR`, and every command that takes
//! a folder), and the folder walk itself.
//!
//! The walk ends on any tree: each folder is entered once, known by its device and inode (by its
//! canonical path where there are none), so a link back up the tree is walked no second time; it
//! goes at most [`MAX_DEPTH`] folders deep and lists at most [`MAX_FILES`] files, saying so when it
//! stops early. Only regular files are listed from a folder (a FIFO named `*.csv` would block
//! the reader; a socket or device is no recording), and one file reached by several paths, given
//! or walked, is listed once; each is a note.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Extensions read as recordings (case-insensitive): tables, CAN logs (candump, ASC, PCAN trace,
/// BLF), MDF4, VBOX, MATLAB.
pub const RECORDING_EXTENSIONS: [&str; 11] = ["csv", "txt", "tsv", "log", "asc", "trc", "blf", "mf4", "mdf", "vbo", "mat"];
/// Deepest folder the walk enters below the one given.
pub const MAX_DEPTH: usize = 32;
/// Most files one walk lists.
pub const MAX_FILES: usize = 100_000;

/// Whether `path` is named like a recording.
pub fn is_recording(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| RECORDING_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// "(.csv, .txt, …)" for messages.
pub fn extension_list() -> String {
    RECORDING_EXTENSIONS.iter().map(|e| format!(".{e}")).collect::<Vec<_>>().join(", ")
}

/// What [`expand`] found.
#[derive(Debug, Default)]
pub struct Listing {
    pub files: Vec<PathBuf>,
    /// One sentence per folder that could not be read, held no recording, or stopped early.
    pub problems: Vec<String>,
    /// What was left out on purpose: special files, a file or folder reached a second time.
    pub notes: Vec<String>,
}

/// A file's identity: device and inode on Unix, the canonical path elsewhere.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum FileId {
    #[cfg(unix)]
    Inode(u64, u64),
    #[cfg_attr(unix, allow(dead_code))]
    Path(PathBuf),
}

fn file_id(path: &Path, meta: &std::fs::Metadata) -> FileId {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = path;
        FileId::Inode(meta.dev(), meta.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        FileId::Path(std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()))
    }
}

struct Walk {
    out: Listing,
    dirs: HashSet<FileId>,
    files: HashSet<FileId>,
    repeated: usize,
    special: Vec<PathBuf>,
}

impl Walk {
    /// Adds a file once; `walked`: found in a folder (then only a regular file is taken).
    fn file(&mut self, p: PathBuf, meta: Option<std::fs::Metadata>, walked: bool) {
        match meta {
            Some(m) if !m.is_file() && walked => self.special.push(p),
            Some(m) => {
                if self.files.insert(file_id(&p, &m)) {
                    self.out.files.push(p);
                } else {
                    self.repeated += 1;
                }
            }
            // What cannot be looked at is passed on: its reader names the problem.
            None => self.out.files.push(p),
        }
    }

    fn walk(&mut self, dir: &Path, depth: usize) {
        let entries = match std::fs::read_dir(dir) {
            Ok(e) => e,
            Err(e) => return self.out.problems.push(format!("{}: cannot read the folder: {e}", dir.display())),
        };
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if self.out.files.len() >= MAX_FILES {
                return self.out.problems.push(format!("{}: more than {MAX_FILES} recordings; the rest were not listed", dir.display()));
            }
            // Links are followed; the folder they lead to is walked once.
            let Ok(meta) = std::fs::metadata(&p) else { continue };
            if meta.is_dir() {
                if !self.dirs.insert(file_id(&p, &meta)) {
                    continue;
                }
                if depth >= MAX_DEPTH {
                    self.out.problems.push(format!("{}: deeper than {MAX_DEPTH} folders; not walked", p.display()));
                    continue;
                }
                self.walk(&p, depth + 1);
            } else if is_recording(&p) {
                self.file(p, Some(meta), true);
            }
        }
    }
}

/// The files of `paths`: files as given, folders walked (sorted, recordings only), each file once.
pub fn expand(paths: &[PathBuf]) -> Listing {
    let mut w = Walk { out: Listing::default(), dirs: HashSet::new(), files: HashSet::new(), repeated: 0, special: Vec::new() };
    for p in paths {
        match std::fs::metadata(p) {
            Ok(m) if m.is_dir() => {
                let before = w.out.files.len();
                if w.dirs.insert(file_id(p, &m)) {
                    w.walk(p, 0);
                }
                if w.out.files.len() == before && w.repeated == 0 {
                    w.out.problems.push(format!("{}: the folder holds no recording ({})", p.display(), extension_list()));
                }
            }
            // A pipe given by name (`<(zcat run.csv.gz)`) is read as the user asked.
            Ok(m) => w.file(p.clone(), Some(m), false),
            Err(_) => w.file(p.clone(), None, false),
        }
    }
    if w.repeated > 0 {
        w.out.notes.push(format!("{} file(s) reached by more than one path (given twice, or through a link) were read once", w.repeated));
    }
    if let Some(first) = w.special.first() {
        w.out.notes.push(format!(
            "{} is not a regular file (a pipe, socket or device) and was not read{}",
            first.display(),
            if w.special.len() > 1 { format!("; nor were {} more such", w.special.len() - 1) } else { String::new() }
        ));
    }
    w.out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_walk_finds_every_kind_and_ends_on_a_link_loop() {
        let dir = std::env::temp_dir().join(format!("steertune-files-{}", std::process::id()));
        let sub = dir.join("sub");
        std::fs::create_dir_all(&sub).unwrap();
        for name in ["a.csv", "b.MF4", "c.log", "d.asc", "e.json", "sub/f.tsv"] {
            std::fs::write(dir.join(name), b"x").unwrap();
        }
        #[cfg(unix)]
        std::os::unix::fs::symlink(&dir, sub.join("loop")).unwrap();
        let l = expand(std::slice::from_ref(&dir));
        let names: Vec<String> = l.files.iter().map(|f| f.strip_prefix(&dir).unwrap().display().to_string()).collect();
        assert_eq!(names, ["a.csv", "b.MF4", "c.log", "d.asc", "sub/f.tsv"]);
        assert!(l.problems.is_empty() && l.notes.is_empty(), "{l:?}");
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let l = expand(&[empty]);
        assert!(l.problems[0].contains("holds no recording (.csv, .txt"), "{l:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Issue 34: two links back up the tree, a FIFO named like a recording, one file given by
    /// three paths: the walk ends, lists each file once and says what it left out.
    #[cfg(unix)]
    #[test]
    fn links_up_the_tree_fifos_and_repeated_paths_are_walked_once() {
        let dir = std::env::temp_dir().join(format!("steertune-walk-{}", std::process::id()));
        let sub = dir.join("a/b");
        std::fs::create_dir_all(&sub).unwrap();
        std::fs::write(dir.join("r.csv"), b"x").unwrap();
        std::fs::write(sub.join("s.csv"), b"x").unwrap();
        std::os::unix::fs::symlink("..", sub.join("up")).unwrap();
        std::os::unix::fs::symlink("../..", sub.join("up2")).unwrap();
        std::os::unix::fs::symlink(dir.join("r.csv"), dir.join("link.csv")).unwrap();
        let fifo = dir.join("pipe.csv");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
        let l = expand(std::slice::from_ref(&dir));
        let names: Vec<String> = l.files.iter().map(|f| f.strip_prefix(&dir).unwrap().display().to_string()).collect();
        assert_eq!(names, ["a/b/s.csv", "link.csv"], "r.csv is link.csv's file, read once: {l:?}");
        assert!(l.problems.is_empty(), "{l:?}");
        assert!(l.notes.iter().any(|n| n.contains("read once")), "{l:?}");
        if made {
            assert!(l.notes.iter().any(|n| n.contains("pipe.csv is not a regular file")), "{l:?}");
        }
        let r = dir.join("r.csv");
        let l = expand(&[r.clone(), r.clone(), dir.join(".").join("r.csv")]);
        assert_eq!(l.files, vec![r], "one file given three times is read once");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
