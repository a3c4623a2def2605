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
