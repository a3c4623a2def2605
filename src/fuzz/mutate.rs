//! The seeded mutator: one input file made odd in one to three ways. Numbers (outside comments
//! and strings) replaced by extremes, NaN, infinities, their negation or a power of ten more
//! or less; lines deleted, duplicated and swapped; the file truncated at a random byte; a
//! stray byte inserted (a separator, a quote, a bracket, a NUL, a byte that is not UTF-8).

/// SplitMix64: a small, fast generator whose stream is a function of its seed alone.
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// One change made to a file.
#[derive(Clone, Debug, PartialEq)]
pub enum Op {
    /// The number `from` (as written) at byte `at` replaced by `to`.
    Number {
        at: usize,
        from: String,
        to: String,
    },
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Truncate(usize),
    InsertByte {
        at: usize,
        byte: u8,
    },
}

impl Op {
    pub fn describe(&self) -> String {
        match self {
            Op::Number { at, from, to } => format!("number {from} at byte {at} -> {to}"),
            Op::DeleteLine(l) => format!("line {} deleted", l + 1),
            Op::DuplicateLine(l) => format!("line {} duplicated", l + 1),
            Op::SwapLines(a, b) => format!("lines {} and {} swapped", a + 1, b + 1),
            Op::Truncate(n) => format!("truncated to {n} bytes"),
            Op::InsertByte { at, byte } => format!("byte 0x{byte:02x} inserted at {at}"),
        }
    }
}

/// The bytes a stray insertion writes: separators, quotes, brackets, a NUL, a carriage
/// return, and bytes that are not UTF-8.
const STRAY: &[u8] = b",;=\"'[]{}#\0\r\n\t-.e\xff\xc3";

/// Where the numbers of `text` are: (start, end) byte ranges of tokens that read as a number,
/// outside `#` comments and `"` strings, not part of a word (a key such as `a_kgm2`).
pub(crate) fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let (mut in_str, mut in_comment) = (false, false);
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        if c == b'\n' {
            in_comment = false;
            in_str = false;
            i += 1;
            continue;
        }
        if in_comment {
            i += 1;
            continue;
        }
        if in_str {
            if c == b'\\' {
                i += 2;
                continue;
            }
            in_str = c != b'"';
            i += 1;
            continue;
        }
        match c {
            b'#' => in_comment = true,
            b'"' => in_str = true,
            _ => {}
        }
        let starts = c.is_ascii_digit()
            || (c == b'-' || c == b'+') && i + 1 < text.len() && text[i + 1].is_ascii_digit();
        let boundary = i == 0
            || !(text[i - 1].is_ascii_alphanumeric() || matches!(text[i - 1], b'_' | b'.' | b'-'));
        if starts && boundary {
            let mut j = i + 1;
            while j < text.len()
                && (text[j].is_ascii_alphanumeric() || matches!(text[j], b'.' | b'_' | b'+' | b'-'))
            {
                j += 1;
            }
            let tok = std::str::from_utf8(&text[i..j]).unwrap_or("");
            if tok.replace('_', "").parse::<f64>().is_ok() {
                out.push((i, j));
            }
            i = j;
            continue;
        }
        i += 1;
    }
    out
}

/// A replacement for the number `from`: an extreme, a non-finite value, its negation, or it
/// times a power of ten.
fn replacement(rng: &mut SplitMix64, from: &str) -> String {
    let x: f64 = from.replace('_', "").parse().unwrap_or(1.0);
    match rng.below(14) {
        0 => "0".into(),
        1 => "-0.0".into(),
        2 => "-1".into(),
        3 => "1e-300".into(),
        4 => "1e300".into(),
        5 => "1.7976931348623157e308".into(),
        6 => "nan".into(),
        7 => "inf".into(),
        8 => "-inf".into(),
        9 => "9223372036854775807".into(),
        10 => format!("{:e}", -x),
        11 => format!("{:e}", x + 1.0),
        _ => {
            let k = 1 + rng.below(12) as i32;
            let sign = if rng.below(2) == 0 { 1 } else { -1 };
            format!("{:e}", x * 10f64.powi(sign * k))
        }
    }
}

/// The line starts of `text` (byte offsets; a last line without its newline included).
fn line_starts(text: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        text.iter()
            .enumerate()
            .filter(|(_, c)| **c == b'\n')
            .map(|(i, _)| i + 1),
    );
    if v.last() == Some(&text.len()) && v.len() > 1 {
        v.pop();
    }
    v
}

/// The lines of `text`, each with its newline.
fn lines(text: &[u8]) -> Vec<Vec<u8>> {
    let starts = line_starts(text);
    starts
        .iter()
        .enumerate()
        .map(|(k, s)| text[*s..starts.get(k + 1).copied().unwrap_or(text.len())].to_vec())
        .collect()
}

/// One change to `text`, drawn from `rng`.
fn one(rng: &mut SplitMix64, text: &[u8]) -> (Vec<u8>, Op) {
    let nums = numbers(text);
    let ls = lines(text);
    // Numbers are what files hold most: half the changes are to a number.
    let pick = if !nums.is_empty() && rng.below(2) == 0 {
        0
    } else {
        1 + rng.below(5)
    };
    match pick {
        0 => {
            let (a, b) = nums[rng.below(nums.len())];
            let from = String::from_utf8_lossy(&text[a..b]).to_string();
            let to = replacement(rng, &from);
            let mut t = text[..a].to_vec();
            t.extend_from_slice(to.as_bytes());
            t.extend_from_slice(&text[b..]);
            (t, Op::Number { at: a, from, to })
        }
        1 if !ls.is_empty() => {
            let l = rng.below(ls.len());
            let t = ls
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != l)
                .flat_map(|(_, x)| x.clone())
                .collect();
            (t, Op::DeleteLine(l))
        }
        2 if !ls.is_empty() => {
            let l = rng.below(ls.len());
            let mut v = ls.clone();
            let mut line = v[l].clone();
            if line.last() != Some(&b'\n') {
                line.push(b'\n');
            }
            v.insert(l, line);
            (v.concat(), Op::DuplicateLine(l))
        }
        3 if ls.len() >= 2 => {
            let (a, b) = (rng.below(ls.len()), rng.below(ls.len()));
            let mut v = ls.clone();
            for l in &mut v {
                if l.last() != Some(&b'\n') {
                    l.push(b'\n');
                }
            }
            v.swap(a, b);
            (v.concat(), Op::SwapLines(a, b))
        }
        4 => {
            let n = rng.below(text.len().max(1));
            (text[..n].to_vec(), Op::Truncate(n))
        }
        _ => {
            let at = rng.below(text.len() + 1);
            let byte = STRAY[rng.below(STRAY.len())];
            let mut t = text[..at].to_vec();
            t.push(byte);
            t.extend_from_slice(&text[at..]);
            (t, Op::InsertByte { at, byte })
        }
    }
}

/// `text` changed in one to three ways (60%, 25%, 15%), and the changes made.
pub(crate) fn mutate(rng: &mut SplitMix64, text: &[u8]) -> (Vec<u8>, Vec<Op>) {
    let n = match rng.below(20) {
        0..=11 => 1,
        12..=16 => 2,
        _ => 3,
    };
    let mut t = text.to_vec();
    let mut ops = Vec::new();
    for _ in 0..n {
        let (next, op) = one(rng, &t);
        t = next;
        ops.push(op);
    }
    (t, ops)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_found_outside_comments_strings_and_keys() {
        let t = b"a_kgm2 = 3.2e5 # 7 kg\nname = \"x 13 t\"\nv = [-1.5, 2]\n";
        let found: Vec<&str> = numbers(t)
            .iter()
            .map(|(a, b)| std::str::from_utf8(&t[*a..*b]).unwrap())
            .collect();
        assert_eq!(found, ["3.2e5", "-1.5", "2"]);
    }

    #[test]
    fn a_mutant_is_a_function_of_its_seed() {
        let t = b"x = 1.0\ny = 2.0\n# c\nz = [3, 4]\n";
        let a = mutate(&mut SplitMix64::new(9), t);
        let b = mutate(&mut SplitMix64::new(9), t);
        assert_eq!(a, b);
        let differs = (0..50).any(|s| mutate(&mut SplitMix64::new(s), t).0 != a.0);
        assert!(differs);
    }
}
