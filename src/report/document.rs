//! A report as a list of blocks, rendered two ways with the same content: Markdown
//! (report.md, with the figures beside it as SVG files) and one self-contained HTML page
//! (report.html, figures inlined as SVG, no network).

use super::figure::esc;

/// One block of a report.
#[derive(Clone, Debug)]
pub enum Block {
    /// A heading of level 1..=3.
    Heading(u8, String),
    /// A paragraph; `**bold**` and `` `code` `` are understood in both renderings.
    Para(String),
    /// A bullet list.
    List(Vec<String>),
    /// A table: header, rows (every row as wide as the header).
    Table(Vec<String>, Vec<Vec<String>>),
    /// A figure: its file name beside report.md, its caption and its SVG.
    Figure {
        file: String,
        caption: String,
        svg: String,
    },
}

/// A report: blocks in order.
#[derive(Clone, Debug, Default)]
pub struct Document {
    pub blocks: Vec<Block>,
}

/// A Markdown table cell: pipes escaped, no line breaks.
fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// `**b**` and `` `c` `` to HTML, the rest escaped.
fn inline_html(s: &str) -> String {
    let mut out = String::new();
    let (mut bold, mut code) = (false, false);
    let mut rest = s;
    while !rest.is_empty() {
        if !code && rest.starts_with("**") {
            out += if bold { "</b>" } else { "<b>" };
            bold = !bold;
            rest = &rest[2..];
        } else if rest.starts_with('`') {
            out += if code { "</code>" } else { "<code>" };
            code = !code;
            rest = &rest[1..];
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out += &esc(&c.to_string());
            rest = &rest[c.len_utf8()..];
        }
    }
    if code {
        out += "</code>";
    }
    if bold {
        out += "</b>";
    }
    out
}

impl Document {
    pub fn h(&mut self, level: u8, s: impl Into<String>) {
        self.blocks.push(Block::Heading(level, s.into()));
    }
    pub fn p(&mut self, s: impl Into<String>) {
        self.blocks.push(Block::Para(s.into()));
    }
    pub fn list(&mut self, items: Vec<String>) {
        self.blocks.push(Block::List(items));
    }
    pub fn table(&mut self, header: &[&str], rows: Vec<Vec<String>>) {
        self.blocks.push(Block::Table(
            header.iter().map(|s| s.to_string()).collect(),
            rows,
        ));
    }
    pub fn figure(&mut self, file: &str, caption: &str, svg: String) {
        self.blocks.push(Block::Figure {
            file: file.into(),
            caption: caption.into(),
            svg,
        });
    }

    /// The figures' (file, svg), to be written beside report.md.
    pub fn figures(&self) -> Vec<(&str, &str)> {
        self.blocks
            .iter()
            .filter_map(|b| match b {
                Block::Figure { file, svg, .. } => Some((file.as_str(), svg.as_str())),
                _ => None,
            })
            .collect()
    }

    pub fn markdown(&self) -> String {
        let mut md = String::new();
        for b in &self.blocks {
            match b {
                Block::Heading(l, s) => {
                    md += &format!("{} {s}\n\n", "#".repeat(*l as usize));
                }
                Block::Para(s) => md += &format!("{s}\n\n"),
                Block::List(items) => {
                    for i in items {
                        md += &format!("- {i}\n");
                    }
                    md += "\n";
                }
                Block::Table(h, rows) => {
                    let line = |cells: &[String]| {
                        let c: Vec<String> = cells.iter().map(|c| md_cell(c)).collect();
                        format!("| {} |\n", c.join(" | "))
                    };
                    md += &line(h);
                    md += &format!("|{}\n", "---|".repeat(h.len()));
                    for r in rows {
                        md += &line(r);
                    }
                    md += "\n";
                }
                Block::Figure { file, caption, .. } => {
                    md += &format!("![{caption}]({file})\n\n*{caption}*\n\n");
                }
            }
        }
        md
    }

    pub fn html(&self, title: &str) -> String {
        let mut h = format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta \
                charset=\"utf-8\"><title>{}</title><style>{}</style></head><body>\n",
            esc(title),
            "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
             table{border-collapse:collapse;margin:0.5em 0 1.5em}\
             th,td{border:1px solid #ccc;padding:3px 8px;text-align:right;font-size:13px}\
             th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}\
             figure{margin:1em 0 2em}figcaption{font-size:13px;color:#555}\
             code{background:#f3f3f3;padding:0 3px}svg{max-width:100%;height:auto}"
        );
        for b in &self.blocks {
            match b {
                Block::Heading(l, s) => h += &format!("<h{l}>{}</h{l}>\n", inline_html(s)),
                Block::Para(s) => h += &format!("<p>{}</p>\n", inline_html(s)),
                Block::List(items) => {
                    h += "<ul>";
                    for i in items {
                        h += &format!("<li>{}</li>", inline_html(i));
                    }
                    h += "</ul>\n";
                }
                Block::Table(head, rows) => {
                    h += "<table><tr>";
                    for c in head {
                        h += &format!("<th>{}</th>", inline_html(c));
                    }
                    h += "</tr>";
                    for r in rows {
                        h += "<tr>";
                        for c in r {
                            h += &format!("<td>{}</td>", inline_html(c));
                        }
                        h += "</tr>";
                    }
                    h += "</table>\n";
                }
                Block::Figure {
                    file, caption, svg, ..
                } => {
                    h += &format!(
                        "<figure id=\"{}\">{}<figcaption>{}</figcaption></figure>\n",
                        esc(file),
                        svg.trim_end(),
                        inline_html(caption)
                    );
                }
            }
        }
        h += "</body></html>\n";
        h
    }
}

/// Check that every table of a Markdown text is well-formed: a header row, a separator row
/// of as many cells, and every row as wide (escaped pipes do not split cells). The first bad
/// line's number and what is wrong.
pub fn check_markdown_tables(md: &str) -> Result<usize, String> {
    let cells = |l: &str| -> usize {
        let inner = l.trim().trim_start_matches('|').trim_end_matches('|');
        let mut n = 1;
        let mut prev = ' ';
        for c in inner.chars() {
            if c == '|' && prev != '\\' {
                n += 1;
            }
            prev = c;
        }
        n
    };
    let lines: Vec<&str> = md.lines().collect();
    let (mut i, mut tables) = (0, 0);
    while i < lines.len() {
        if lines[i].trim_start().starts_with('|') {
            let width = cells(lines[i]);
            let sep = lines.get(i + 1).copied().unwrap_or("");
            let sep_ok = sep.trim_start().starts_with('|')
                && sep.chars().all(|c| "|-: ".contains(c))
                && cells(sep) == width;
            if !sep_ok {
                return Err(format!(
                    "line {}: a table header of {width} cells without a matching separator",
                    i + 1
                ));
            }
            let mut j = i + 2;
            while j < lines.len() && lines[j].trim_start().starts_with('|') {
                if cells(lines[j]) != width {
                    return Err(format!(
                        "line {}: {} cells where the header has {width}",
                        j + 1,
                        cells(lines[j])
                    ));
                }
                j += 1;
            }
            tables += 1;
            i = j;
        } else {
            i += 1;
        }
    }
    Ok(tables)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pipes_in_cells_are_escaped_and_tables_check() {
        let mut d = Document::default();
        d.table(
            &["mean |alpha(ts)| deg", "b"],
            vec![vec!["1".into(), "x|y".into()]],
        );
        let md = d.markdown();
        assert_eq!(check_markdown_tables(&md), Ok(1));
        assert!(check_markdown_tables("| a | b |\n|---|---|\n| 1 | 2 | 3 |\n").is_err());
        assert!(check_markdown_tables("| a | b |\n| 1 | 2 |\n").is_err());
        let h = d.html("t");
        assert!(h.contains("<td>x|y</td>") && h.contains("mean |alpha(ts)| deg"));
    }

    #[test]
    fn inline_markup_in_html() {
        assert_eq!(inline_html("**a** `b<c`"), "<b>a</b> <code>b&lt;c</code>");
    }
}
