//! What is a recording on disk: the one list of extensions every reader of folders uses (the
//! window's open dialog, drag and drop and folder walk, `report DIR`, and every command that takes
//! a folder), and the folder walk itself.
//!
//! The walk ends on any tree: symbolic links to folders are not followed (a link back to a parent
//! would loop), it goes at most [`MAX_DEPTH`] folders deep and lists at most [`MAX_FILES`] files,
//! saying so when it stops early.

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

/// The files of `paths`: files as given, folders walked (sorted, recordings only). Returns the
/// files and one sentence per folder that could not be read, held no recording, or stopped early.
pub fn expand(paths: &[PathBuf]) -> (Vec<PathBuf>, Vec<String>) {
    let mut files = Vec::new();
    let mut problems = Vec::new();
    for p in paths {
        if p.is_dir() {
            let before = files.len();
            walk(p, 0, &mut files, &mut problems);
            if files.len() == before {
                problems.push(format!("{}: the folder holds no recording ({})", p.display(), extension_list()));
            }
        } else {
            files.push(p.clone());
        }
    }
    (files, problems)
}

fn walk(dir: &Path, depth: usize, files: &mut Vec<PathBuf>, problems: &mut Vec<String>) {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) => return problems.push(format!("{}: cannot read the folder: {e}", dir.display())),
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if files.len() >= MAX_FILES {
            return problems.push(format!("{}: more than {MAX_FILES} recordings; the rest were not listed", dir.display()));
        }
        // A link to a folder is not followed: it may lead back up the tree.
        let link = std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink());
        if p.is_dir() {
            if link {
                continue;
            }
            if depth >= MAX_DEPTH {
                problems.push(format!("{}: deeper than {MAX_DEPTH} folders; not walked", p.display()));
                continue;
            }
            walk(&p, depth + 1, files, problems);
        } else if is_recording(&p) {
            files.push(p);
        }
    }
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
        let (files, problems) = expand(std::slice::from_ref(&dir));
        let names: Vec<String> = files.iter().map(|f| f.strip_prefix(&dir).unwrap().display().to_string()).collect();
        assert_eq!(names, ["a.csv", "b.MF4", "c.log", "d.asc", "sub/f.tsv"]);
        assert!(problems.is_empty(), "{problems:?}");
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let (_, problems) = expand(&[empty]);
        assert!(problems[0].contains("holds no recording (.csv, .txt"), "{problems:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
