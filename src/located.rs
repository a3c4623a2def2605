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

/// 1-based line and column of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}
