//! Atomic output: write to a temporary file in the target directory, then rename, so a
//! reader (or a CI step) never sees a partial file.
use crate::error::{Result, TsfcError};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |source| TsfcError::Write {
        file: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| err(std::io::Error::other("not a file path")))?;
    remove_stale(dir, &format!(".{}.tmp", name.to_string_lossy()));
    let tmp = dir.join(format!(".{}.tmp{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// The text of an input file; `what` names its kind ("spec", "results file") in the error.
pub fn read_text(path: &Path, what: &'static str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| TsfcError::Read {
        file: path.to_path_buf(),
        what,
        source,
    })
}

/// The file that marks a folder as a tsfc output set (and lists it); written with the set.
pub const MANIFEST: &str = ".tsfc-output";

/// Writes the files `(name, bytes)` as one set into `dir`: into a temporary sibling folder
/// first, then renamed into place, so a reader sees the old set or the new one, never a mix
/// (between the two renames that replace an old set, `dir` is briefly absent). An existing
/// `dir` is replaced only when it is empty or a previous tsfc output (it has [`MANIFEST`]);
/// anything else is refused, so no one's own files are removed. Temporary files and folders
/// left by killed tsfc processes next to `dir` are removed first.
pub fn write_files_atomic(dir: &Path, files: &[(&str, &[u8])]) -> Result<()> {
    let err = |source| TsfcError::Write {
        file: dir.to_path_buf(),
        source,
    };
    let target = if dir.exists() {
        dir.canonicalize().map_err(err)?
    } else {
        dir.to_path_buf()
    };
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => Path::new(".").to_path_buf(),
    };
    let name = target
        .file_name()
        .ok_or_else(|| err(std::io::Error::other("not a folder path")))?
        .to_string_lossy()
        .into_owned();
    std::fs::create_dir_all(&parent).map_err(err)?;
    check_replaceable(&target).map_err(err)?;
    remove_stale(&parent, &format!(".{name}.tmp"));
    remove_stale(&parent, &format!(".{name}.old"));
    let pid = std::process::id();
    let tmp = parent.join(format!(".{name}.tmp{pid}"));
    let old = parent.join(format!(".{name}.old{pid}"));
    let result = write_set(&tmp, files).and_then(|()| swap_into_place(&tmp, &target, &old));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result.map_err(err)
}

/// A folder may be replaced when it does not exist, is empty, or holds a tsfc manifest.
fn check_replaceable(dir: &Path) -> std::io::Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(std::io::Error::other("exists and is not a folder"));
    }
    let empty = std::fs::read_dir(dir)?.next().is_none();
    if empty || dir.join(MANIFEST).exists() {
        Ok(())
    } else {
        Err(std::io::Error::other(format!(
            "exists and holds files tsfc did not write (no {MANIFEST} manifest); choose a new folder or empty it"
        )))
    }
}

fn write_set(tmp: &Path, files: &[(&str, &[u8])]) -> std::io::Result<()> {
    if tmp.exists() {
        std::fs::remove_dir_all(tmp)?;
    }
    std::fs::create_dir(tmp)?;
    let mut names = Vec::new();
    for (name, bytes) in files {
        let mut f = std::fs::File::create(tmp.join(name))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        names.push(*name);
    }
    let manifest = format!(
        "written by tsfc {} as one set:\n{}\n",
        env!("CARGO_PKG_VERSION"),
        names.join("\n")
    );
    std::fs::write(tmp.join(MANIFEST), manifest)
}

fn swap_into_place(tmp: &Path, target: &Path, old: &Path) -> std::io::Result<()> {
    if !target.exists() {
        return std::fs::rename(tmp, target);
    }
    std::fs::rename(target, old)?;
    if let Err(e) = std::fs::rename(tmp, target) {
        let _ = std::fs::rename(old, target);
        return Err(e);
    }
    let _ = std::fs::remove_dir_all(old);
    Ok(())
}

/// Removes `<prefix><pid>` entries of `dir` whose process is gone (Linux: no `/proc/<pid>`;
/// elsewhere nothing is removed, as liveness cannot be told).
fn remove_stale(dir: &Path, prefix: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix(prefix) else { continue };
        if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) || pid == std::process::id().to_string() {
            continue;
        }
        if !Path::new("/proc").join(pid).exists() {
            let p = e.path();
            let _ = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_file_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.json");
        write_atomic(&p, b"{}").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"{}");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
        assert!(write_atomic(&dir.path().join("missing/x.json"), b"x").is_err());
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_folder_is_replaced_as_a_set_and_stale_temporaries_are_removed() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("sweep");
        write_files_atomic(&out, &[("a.json", b"1"), ("a.csv", b"1")]).unwrap();
        // A killed run left these (pid 4194305 is above Linux's pid_max, so never alive).
        std::fs::write(root.path().join(".sweep.tmp4194305"), b"partial").unwrap();
        std::fs::write(out.join(".a.json.tmp4194305"), b"partial").unwrap();
        // The new set has fewer files: nothing of the old set survives beside it.
        write_files_atomic(&out, &[("a.json", b"2")]).unwrap();
        assert_eq!(names(&out), vec![MANIFEST.to_string(), "a.json".into()]);
        assert_eq!(std::fs::read(out.join("a.json")).unwrap(), b"2");
        assert_eq!(names(root.path()), vec!["sweep".to_string()]);
        write_atomic(&out.join("a.json"), b"3").unwrap();
        assert!(!names(&out).iter().any(|n| n.contains(".tmp")));
    }

    #[test]
    fn a_folder_with_files_tsfc_did_not_write_is_never_replaced() {
        let root = tempfile::tempdir().unwrap();
        std::fs::write(root.path().join("mine.txt"), b"keep").unwrap();
        let e = write_files_atomic(root.path(), &[("a.json", b"1")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("did not write"), "{e}");
        assert_eq!(std::fs::read(root.path().join("mine.txt")).unwrap(), b"keep");
        // An empty folder is fine.
        let empty = root.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        write_files_atomic(&empty, &[("a.json", b"1")]).unwrap();
        assert!(empty.join("a.json").exists());
    }
}
