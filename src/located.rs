//! Messages located in the files users write (campaign specs, vehicle files):
//! "file:line:column: key: message", or "file: message" where there is no location.

/// The message at (line, column) of `file` about `key`; line 0 for none (the file could not
/// be read).
pub(crate) fn located(file: &str, line: usize, column: usize, key: &str, message: &str) -> String {
    if line == 0 {
        format!("{file}: {message}")
    } else {
        format!("{file}:{line}:{column}: {key}: {message}")
    }
}

/// The key written on the line of byte `offset` in `text` (`key = ...` or a `[table]`
/// header), to name the field of a TOML parser's message; `fallback` where the line has none.
pub(crate) fn key_on_line(text: &str, offset: usize, fallback: &str) -> String {
    let (line, _) = line_col(text, offset);
    text.lines()
        .nth(line.saturating_sub(1))
        .and_then(|l| l.split('=').next())
        .map(|k| k.trim().trim_matches(|c| c == '[' || c == ']').to_string())
        .filter(|k| !k.is_empty())
        .unwrap_or_else(|| fallback.to_string())
}

/// 1-based line and column of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}

/// The full key of the value at byte `offset` of a TOML text, for a parse error there: the
/// table it is in (`[dispersions]`, `[[case]]`), the key on its line, and, inside an inline
/// table, the key whose value the `message` quotes (`dispersions.h0_m.sigma`).
pub(crate) fn key_path_at(text: &str, offset: usize, message: &str, fallback: &str) -> String {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = &text[line_start..line_end];
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        });
    let key = match line.split_once('=') {
        Some((k, _)) if !line.trim_start().starts_with('[') => k.trim().to_string(),
        _ => return key_on_line(text, offset, fallback),
    };
    let mut path: Vec<String> = table.into_iter().filter(|t| !t.is_empty()).collect();
    path.push(key);
    // Inside `{ ... }`: the inner key whose value the message quotes ("a" in `string "a"`,
    // 3 in `integer `3``), or the inner key the error points into.
    if let Some(open) = line.find('{') {
        let inner = &line[open + 1..];
        let quoted = message
            .split(['`', '"'])
            .nth(1)
            .filter(|q| !q.is_empty())
            .map(str::to_string);
        let at = (offset - line_start).saturating_sub(open + 1);
        let mut chosen = None;
        for item in inner.split(',') {
            if let Some((k, v)) = item.split_once('=') {
                let v = v.trim().trim_end_matches('}').trim().trim_matches('"');
                let start = item.as_ptr() as usize - inner.as_ptr() as usize;
                let hit = match &quoted {
                    Some(q) => v == q,
                    None => (start..start + item.len()).contains(&at),
                };
                if hit {
                    chosen = Some(k.trim().to_string());
                    break;
                }
            }
        }
        if let Some(k) = chosen {
            path.push(k);
        }
    }
    path.join(".")
}

/// A TOML parser's message in words where it is not (a whole number past 64 bits).
pub(crate) fn plain_message(message: &str) -> String {
    if let Some(rest) = message.strip_prefix("invalid type: integer `") {
        if let Some((n, _)) = rest.split_once("` as i128") {
            return format!(
                "{n} is too large: whole numbers here are at most {} ",
                i64::MAX
            )
            .trim_end()
            .to_string();
        }
    }
    message.to_string()
}

/// A key a TOML deserializer found missing, said where it belongs.
pub(crate) struct MissingKey {
    /// `x`, or `table.x` for a key of a table.
    pub key: String,
    pub message: String,
    /// A top-level key: said without a line (the parser points at the file's start, line 1,
    /// whatever is written there); a table's key is said at the table's header.
    pub top: bool,
}

/// The missing key of a TOML deserializer's "missing field `x`" message at `span`, or None for
/// any other message.
pub(crate) fn missing_key(
    text: &str,
    span: std::ops::Range<usize>,
    message: &str,
) -> Option<MissingKey> {
    let field = message
        .strip_prefix("missing field `")?
        .split('`')
        .next()?
        .to_string();
    if span.start == 0 && !text.starts_with('[') {
        return Some(MissingKey {
            message: format!("missing the top-level key `{field}`"),
            key: field,
            top: true,
        });
    }
    let table = key_on_line(text, span.start, "");
    Some(MissingKey {
        key: if table.is_empty() {
            field.clone()
        } else {
            format!("{table}.{field}")
        },
        message: format!("missing field `{field}`"),
        top: false,
    })
}

/// The text of a file a user names, refusing anything but a regular file: opening a named
/// pipe blocks until a writer comes (for ever, in a batch job), and a directory or a device
/// is no file to read.
pub(crate) fn read_user_file(path: &std::path::Path) -> std::io::Result<String> {
    let kind = std::fs::metadata(path)?.file_type();
    if !kind.is_file() {
        #[cfg(unix)]
        let fifo = std::os::unix::fs::FileTypeExt::is_fifo(&kind);
        #[cfg(not(unix))]
        let fifo = false;
        let what = if kind.is_dir() {
            "a directory"
        } else if fifo {
            "a named pipe (FIFO)"
        } else {
            "a device or socket"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}, not a regular file"),
        ));
    }
    std::fs::read_to_string(path)
}

#[cfg(test)]
mod key_path_tests {
    use super::*;

    #[test]
    fn a_key_is_named_in_full() {
        let t =
            "name = \"x\"\nruns = 10\n[dispersions]\nh0_m = { dist = \"normal\", sigma = \"a\" }\n";
        let at = t.find("{ dist").unwrap();
        assert_eq!(
            key_path_at(t, at, "invalid type: string \"a\", expected f64", "(spec)"),
            "dispersions.h0_m.sigma"
        );
        assert_eq!(key_path_at(t, t.find("10").unwrap(), "x", "(spec)"), "runs");
        assert_eq!(
            plain_message("invalid type: integer `99999999999999999999` as i128, expected i64"),
            "99999999999999999999 is too large: whole numbers here are at most 9223372036854775807"
        );
    }
}
