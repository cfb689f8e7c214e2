//! The one check for a path read from a dataset folder (a manifest's file table, `index.jsonl`,
//! a label's image paths, annotation files): such a path names a file *inside* the dataset, so
//! whoever wrote the folder — a cluster job, a colleague, a scratch disk — cannot make parallax
//! read or write anywhere else.
//!
//! A dataset path is accepted only when, in this order:
//! 1. it is not empty and at most [`MAX_PATH_BYTES`] bytes long;
//! 2. it holds no NUL or other control character;
//! 3. it uses `/` only: no `\` (a Windows separator) and no `:` (a drive or stream prefix);
//! 4. it does not start with `/` (absolute);
//! 5. every `/`-separated component is non-empty (no `a//b`, no trailing `/`), is neither `.`
//!    nor `..`, and is at most [`MAX_COMPONENT_BYTES`] bytes long.
//!
//! Writers produce only such paths (`layout::PairPaths`), so the check never refuses an honest
//! dataset.

/// Longest dataset path accepted, in bytes (our own are under 40).
pub const MAX_PATH_BYTES: usize = 1024;

/// Longest path component accepted, in bytes (the usual file-system limit).
pub const MAX_COMPONENT_BYTES: usize = 255;

/// Check that `path` is a dataset path (see the module comment); the error says what is wrong
/// and quotes the path.
pub fn check(path: &str) -> Result<(), String> {
    let refuse = |why: &str| {
        Err(format!(
            "path {:?} is not a path inside the dataset folder: {why}",
            shorten(path)
        ))
    };
    if path.is_empty() {
        return refuse("it is empty");
    }
    if path.len() > MAX_PATH_BYTES {
        return refuse(&format!("longer than {MAX_PATH_BYTES} bytes"));
    }
    if path.chars().any(char::is_control) {
        return refuse("it holds a NUL or control character");
    }
    if path.contains('\\') || path.contains(':') {
        return refuse("only `/` separates folders (no `\\`, no drive or `:`)");
    }
    if path.starts_with('/') {
        return refuse("it is absolute (must be relative to the dataset folder)");
    }
    for component in path.split('/') {
        match component {
            "" => return refuse("it has an empty component (`//` or a trailing `/`)"),
            "." | ".." => return refuse("it has a `.` or `..` component"),
            c if c.len() > MAX_COMPONENT_BYTES => {
                return refuse(&format!(
                    "a component is longer than {MAX_COMPONENT_BYTES} bytes"
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// At most 120 characters of an untrusted string, for an error message: a junk path or hash
/// may be megabytes long.
pub(crate) fn shorten(s: &str) -> String {
    let short: String = s.chars().take(120).collect();
    if short.len() < s.len() {
        format!("{short}…")
    } else {
        short
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn honest_paths_pass() {
        for p in [
            "index.jsonl",
            "images/000000_1.png",
            "labels/1234567.json",
            "annotations/coco_1.json",
            "a.b/c..d/e",
        ] {
            assert_eq!(check(p), Ok(()), "{p}");
        }
    }

    #[test]
    fn hostile_paths_are_refused_with_the_reason() {
        let long_component = "x".repeat(MAX_COMPONENT_BYTES + 1);
        let long_path = "a/".repeat(MAX_PATH_BYTES / 2 + 1);
        let cases: &[(&str, &str)] = &[
            ("", "empty"),
            ("../secret.txt", "`..`"),
            ("images/../../x", "`..`"),
            ("images/..", "`..`"),
            ("./images/a.png", "`.`"),
            ("images/./a.png", "`.`"),
            ("/etc/passwd", "absolute"),
            ("//server/share", "absolute"),
            ("C:/x", "drive"),
            ("images\\..\\x", "`\\`"),
            ("images//a.png", "empty component"),
            ("images/", "empty component"),
            ("a\0b", "NUL"),
            ("a\nb", "control"),
            (&long_component, "component is longer"),
            (&long_path, "longer than 1024"),
        ];
        for (path, why) in cases {
            let e = check(path).expect_err(path);
            assert!(e.contains(why), "{path:?}: {e}");
            assert!(e.contains("not a path inside the dataset folder"), "{e}");
        }
    }

    #[test]
    fn a_huge_path_is_quoted_short() {
        let e = check(&"y".repeat(10_000)).unwrap_err();
        assert!(e.len() < 300, "{} bytes", e.len());
    }
}
