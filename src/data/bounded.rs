//! Bounded reading: every file SteerTune reads is read with a size limit, stated in the error, so
//! `/dev/zero`, a FIFO or a 2 GB sparse file given as a recording is refused after at most the
//! limit instead of filling the memory.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

const MB: u64 = 1 << 20;

/// Largest recording (CSV, candump, ASC, MDF4): two hours of candump log of a modern car.
pub const MAX_RECORDING_BYTES: u64 = 512 * MB;
/// Largest DBC file.
pub const MAX_DBC_BYTES: u64 = 16 * MB;
/// Largest JSON file: a preset, a saved mapping or a session.
pub const MAX_JSON_BYTES: u64 = 16 * MB;
/// Largest `gsa --merge` shard file.
pub const MAX_SHARD_BYTES: u64 = 64 * MB;
/// Largest model library `export-fmu --binary` packs.
pub const MAX_LIBRARY_BYTES: u64 = 64 * MB;

/// Reads at most `limit` bytes of `path`; a longer file (or an endless one, a device or a FIFO)
/// is an error saying the limit: "it is larger than 16 MB, the limit for a DBC file". A regular
/// file's size is checked before anything is read; other files are read in chunks and refused as
/// soon as they pass the limit, so the buffer never grows beyond it.
pub fn read_bounded(path: &Path, limit: u64, what: &str) -> io::Result<Vec<u8>> {
    let too_large = || io::Error::other(format!("it is larger than {}, the limit for {what}", human(limit)));
    // A named pipe blocks its reader until something writes to it, which may be never: only the
    // pipes a shell hands over (`<(zcat run.csv.gz)`, /dev/stdin) are read.
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let handed = ["/dev/fd/", "/proc/self/fd/", "/dev/stdin"].iter().any(|p| path.to_string_lossy().starts_with(p));
        if std::fs::metadata(path).is_ok_and(|m| m.file_type().is_fifo()) && !handed {
            return Err(io::Error::other("it is a named pipe (FIFO), not a file: its reader would wait for a writer"));
        }
    }
    let mut file = File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(io::Error::other("it is a directory, not a file"));
    }
    let hint = if meta.is_file() {
        if meta.len() > limit {
            return Err(too_large());
        }
        meta.len()
    } else {
        0
    };
    let mut buf: Vec<u8> = Vec::new();
    buf.try_reserve_exact(hint as usize + 1).map_err(|_| too_large())?;
    let mut chunk = vec![0u8; 1 << 16];
    loop {
        let n = match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if (buf.len() + n) as u64 > limit {
            return Err(too_large());
        }
        if buf.capacity() < buf.len() + n {
            // Double, but never past the limit.
            let want = (buf.capacity() * 2).max(buf.len() + n).min(limit as usize);
            buf.try_reserve_exact(want - buf.len()).map_err(|_| too_large())?;
        }
        buf.extend_from_slice(&chunk[..n]);
    }
    Ok(buf)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_bounded_text(path: &Path, limit: u64, what: &str) -> io::Result<String> {
    let mut bytes = read_bounded(path, limit, what)?;
    // A byte-order mark (Windows editors write one) is no text.
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("it is not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

fn human(bytes: u64) -> String {
    if bytes.is_multiple_of(MB) {
        format!("{} MB", bytes / MB)
    } else {
        format!("{bytes} bytes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_small_files_and_refuses_large_ones_with_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.dbc");
        std::fs::write(&p, vec![b'a'; 1000]).unwrap();
        assert_eq!(read_bounded(&p, 1000, "a DBC file").unwrap().len(), 1000);
        let e = read_bounded(&p, 999, "a DBC file").unwrap_err().to_string();
        assert!(e.contains("999 bytes") && e.contains("DBC"), "{e}");
        let e = read_bounded(&p, MB, "a DBC file");
        assert!(e.is_ok());
        // A sparse 2 GB file is refused before it is read.
        let big = dir.path().join("big.csv");
        let f = File::create(&big).unwrap();
        f.set_len(2048 * MB).unwrap();
        let t = std::time::Instant::now();
        let e = read_bounded(&big, MAX_RECORDING_BYTES, "a recording").unwrap_err().to_string();
        assert!(e.contains("512 MB"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 1.0);
        assert!(read_bounded(dir.path(), MB, "a DBC file").unwrap_err().to_string().contains("directory"));
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_device_stops_at_the_limit() {
        let zero = Path::new("/dev/zero");
        if !zero.exists() {
            return;
        }
        let e = read_bounded(zero, 4 * MB, "a preset").unwrap_err().to_string();
        assert!(e.contains("larger than 4 MB, the limit for a preset"), "{e}");
    }
}
