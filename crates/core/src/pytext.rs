//! Python's text conventions, for messages that must read byte for byte as the Python
//! package's did: `repr()` of a float and of a string, the `g` format (`f"{x:.4g}"`),
//! `str(pathlib.Path(...))`, `textwrap.fill` and `difflib.get_close_matches`.
//!
//! The plant contract's report (`contract.rs`, `trial.rs`) is written with these, so that the
//! Python package prints the core's texts where it printed its own, unchanged.

use std::collections::HashMap;
use std::path::Path;

/// Python's `repr()` of a float ("10.0", "0.001", "1e-07", "inf", "nan").
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e16).contains(&a) {
        let s = format!("{x:e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let e: i32 = e.parse().unwrap_or(0);
        return format!("{m}e{}{:02}", if e < 0 { "-" } else { "+" }, e.abs());
    }
    let s = format!("{x}");
    if s.contains('.') {
        s
    } else {
        format!("{s}.0")
    }
}

/// Python's `format(x, ".{precision}g")`, with a `+` sign for non-negative values when `plus`
/// (`"+.4g"`): `precision` significant digits, fixed notation for exponents -4 to
/// `precision - 1`, else `1.5e-07`; trailing zeros removed.
pub fn py_g(x: f64, precision: usize, plus: bool) -> String {
    let sign = if x.is_sign_negative() && !x.is_nan() {
        "-"
    } else if plus {
        "+"
    } else {
        ""
    };
    if x.is_nan() {
        return format!("{sign}nan");
    }
    if x.is_infinite() {
        return format!("{sign}inf");
    }
    let p = precision.max(1);
    let a = x.abs();
    let sci = format!("{:.*e}", p - 1, a);
    let (mantissa, exp) = sci.split_once('e').expect("LowerExp has an exponent");
    let exp: i32 = exp.parse().expect("an integer exponent");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if -4 <= exp && exp < p as i32 {
        let decimals = (p as i32 - 1 - exp) as usize;
        format!("{sign}{}", strip(&format!("{a:.decimals$}")))
    } else {
        format!("{sign}{}e{}{:02}", strip(mantissa), if exp < 0 { "-" } else { "+" }, exp.abs())
    }
}

/// Python's `repr()` of a string: single quotes unless it holds a single quote and no double
/// one; backslashes, the quote and control characters escaped.
pub fn py_repr_str(s: &str) -> String {
    let quote = if s.contains('\'') && !s.contains('"') { '"' } else { '\'' };
    let mut out = String::with_capacity(s.len() + 2);
    out.push(quote);
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c if (c as u32) < 0x20 || (0x7f..0xa0).contains(&(c as u32)) => {
                out.push_str(&format!("\\x{:02x}", c as u32));
            }
            c => out.push(c),
        }
    }
    out.push(quote);
    out
}

/// Python's `repr()` of a value that `tomllib` read (str, int, float, bool, list, dict; a date
/// or time is shown as its TOML text, quoted).
pub fn py_repr_toml(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => py_repr_str(s),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => py_float(*x),
        toml::Value::Boolean(b) => if *b { "True" } else { "False" }.into(),
        toml::Value::Array(a) => format!("[{}]", a.iter().map(py_repr_toml).collect::<Vec<_>>().join(", ")),
        toml::Value::Table(t) => format!(
            "{{{}}}",
            t.iter().map(|(k, v)| format!("{}: {}", py_repr_str(k), py_repr_toml(v))).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Datetime(d) => py_repr_str(&d.to_string()),
    }
}

/// `str(pathlib.PurePosixPath(path))`: repeated separators and `.` components dropped, no
/// trailing separator, `.` for an empty path (a leading `//` is kept, as POSIX allows).
pub fn py_path(path: &Path) -> String {
    let s = path.to_string_lossy();
    let root = if s.starts_with("//") && !s.starts_with("///") {
        "//"
    } else if s.starts_with('/') {
        "/"
    } else {
        ""
    };
    let parts: Vec<&str> = s.split('/').filter(|p| !p.is_empty() && *p != ".").collect();
    if root.is_empty() && parts.is_empty() {
        return ".".into();
    }
    format!("{root}{}", parts.join("/"))
}

/// Python's `textwrap.fill(text, width, initial_indent, subsequent_indent,
/// break_on_hyphens=False)` with its other defaults (tabs expanded to 8, whitespace made
/// spaces, long words broken, whitespace dropped at line ends).
pub fn fill(text: &str, width: usize, initial_indent: &str, subsequent_indent: &str) -> String {
    wrap(text, width, initial_indent, subsequent_indent).join("\n")
}

const WHITESPACE: [char; 6] = ['\t', '\n', '\x0b', '\x0c', '\r', ' '];

fn expand_tabs(text: &str) -> String {
    let mut out = String::new();
    let mut column = 0;
    for c in text.chars() {
        match c {
            '\t' => {
                let n = 8 - column % 8;
                out.extend(std::iter::repeat_n(' ', n));
                column += n;
            }
            '\n' | '\r' => {
                out.push(c);
                column = 0;
            }
            c => {
                out.push(c);
                column += 1;
            }
        }
    }
    out
}

fn wrap(text: &str, width: usize, initial_indent: &str, subsequent_indent: &str) -> Vec<String> {
    let munged: String = expand_tabs(text).chars().map(|c| if WHITESPACE.contains(&c) { ' ' } else { c }).collect();
    // chunks: runs of spaces and runs of anything else (wordsep_simple_re), as char vectors
    let mut chunks: Vec<Vec<char>> = Vec::new();
    for c in munged.chars() {
        match chunks.last_mut() {
            Some(last) if (last[0] == ' ') == (c == ' ') => last.push(c),
            _ => chunks.push(vec![c]),
        }
    }
    let blank = |c: &[char]| c.iter().all(|x| x.is_whitespace());
    chunks.reverse();
    let mut lines: Vec<String> = Vec::new();
    while !chunks.is_empty() {
        let mut cur: Vec<Vec<char>> = Vec::new();
        let mut cur_len = 0usize;
        let indent = if lines.is_empty() { initial_indent } else { subsequent_indent };
        let width = width as isize - indent.chars().count() as isize;
        if !lines.is_empty() && blank(chunks.last().expect("not empty")) {
            chunks.pop();
        }
        while let Some(last) = chunks.last() {
            if (cur_len + last.len()) as isize <= width {
                cur_len += last.len();
                cur.push(chunks.pop().expect("not empty"));
            } else {
                break;
            }
        }
        if let Some(last) = chunks.last_mut() {
            if last.len() as isize > width {
                // _handle_long_word, break_long_words=True, break_on_hyphens=False
                let space_left = if width < 1 { 1 } else { (width - cur_len as isize).max(0) as usize };
                let end = space_left.min(last.len());
                let rest = last.split_off(end);
                cur.push(std::mem::replace(last, rest));
                if chunks.last().is_some_and(|c| c.is_empty()) {
                    chunks.pop();
                }
            }
        }
        if cur.last().is_some_and(|c| blank(c)) {
            cur.pop();
        }
        if !cur.is_empty() {
            let body: String = cur.iter().flatten().collect();
            lines.push(format!("{indent}{body}"));
        }
    }
    lines
}

/// Python's `difflib.SequenceMatcher(None, a, b).ratio()` (with its automatic junk heuristic).
pub fn ratio(a: &[char], b: &[char]) -> f64 {
    let total = a.len() + b.len();
    if total == 0 {
        return 1.0;
    }
    2.0 * matches(a, b) as f64 / total as f64
}

/// The number of matching characters of SequenceMatcher's `get_matching_blocks()`.
fn matches(a: &[char], b: &[char]) -> usize {
    // b2j, with the "popular" elements of a long b removed (autojunk)
    let mut b2j: HashMap<char, Vec<usize>> = HashMap::new();
    for (j, c) in b.iter().enumerate() {
        b2j.entry(*c).or_default().push(j);
    }
    if b.len() >= 200 {
        let ntest = b.len() / 100 + 1;
        b2j.retain(|_, js| js.len() <= ntest);
    }
    let longest = |alo: usize, ahi: usize, blo: usize, bhi: usize| -> (usize, usize, usize) {
        let (mut besti, mut bestj, mut bestsize) = (alo, blo, 0usize);
        let mut j2len: HashMap<usize, usize> = HashMap::new();
        for (i, c) in a.iter().enumerate().take(ahi).skip(alo) {
            let mut next: HashMap<usize, usize> = HashMap::new();
            if let Some(js) = b2j.get(c) {
                for &j in js {
                    if j < blo {
                        continue;
                    }
                    if j >= bhi {
                        break;
                    }
                    let k = j.checked_sub(1).and_then(|p| j2len.get(&p)).copied().unwrap_or(0) + 1;
                    next.insert(j, k);
                    if k > bestsize {
                        besti = i + 1 - k;
                        bestj = j + 1 - k;
                        bestsize = k;
                    }
                }
            }
            j2len = next;
        }
        // extend over equal elements that b2j left out (no junk function: popular ones only)
        while besti > alo && bestj > blo && a[besti - 1] == b[bestj - 1] {
            besti -= 1;
            bestj -= 1;
            bestsize += 1;
        }
        while besti + bestsize < ahi && bestj + bestsize < bhi && a[besti + bestsize] == b[bestj + bestsize] {
            bestsize += 1;
        }
        (besti, bestj, bestsize)
    };
    let mut total = 0;
    let mut queue = vec![(0, a.len(), 0, b.len())];
    while let Some((alo, ahi, blo, bhi)) = queue.pop() {
        let (i, j, k) = longest(alo, ahi, blo, bhi);
        if k > 0 {
            total += k;
            if alo < i && blo < j {
                queue.push((alo, i, blo, j));
            }
            if i + k < ahi && j + k < bhi {
                queue.push((i + k, ahi, j + k, bhi));
            }
        }
    }
    total
}

/// Python's `difflib.get_close_matches(word, possibilities, n, cutoff)`: the best `n` of
/// `possibilities` whose SequenceMatcher ratio to `word` is at least `cutoff`, best first
/// (equal ratios: the greater string first, as `heapq.nlargest` orders the pairs).
pub fn get_close_matches<'a, S: AsRef<str>>(word: &str, possibilities: &'a [S], n: usize, cutoff: f64) -> Vec<&'a str> {
    let b: Vec<char> = word.chars().collect();
    let mut fullbcount: HashMap<char, usize> = HashMap::new();
    for c in &b {
        *fullbcount.entry(*c).or_default() += 1;
    }
    let mut result: Vec<(f64, &str)> = Vec::new();
    for x in possibilities {
        let x = x.as_ref();
        let a: Vec<char> = x.chars().collect();
        let total = a.len() + b.len();
        let of = |m: usize| if total == 0 { 1.0 } else { 2.0 * m as f64 / total as f64 };
        // real_quick_ratio, quick_ratio, ratio: each an upper bound of the next
        if of(a.len().min(b.len())) < cutoff {
            continue;
        }
        let mut avail: HashMap<char, isize> = HashMap::new();
        let mut quick = 0;
        for c in &a {
            let left = avail.entry(*c).or_insert_with(|| *fullbcount.get(c).unwrap_or(&0) as isize);
            *left -= 1;
            if *left >= 0 {
                quick += 1;
            }
        }
        if of(quick) < cutoff {
            continue;
        }
        let r = ratio(&a, &b);
        if r >= cutoff {
            result.push((r, x));
        }
    }
    result.sort_by(|p, q| q.0.total_cmp(&p.0).then_with(|| q.1.cmp(p.1)));
    result.into_iter().take(n).map(|(_, x)| x).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g_formats_as_python() {
        // format(x, spec) in Python 3.11
        let cases: &[(f64, usize, bool, &str)] = &[
            (4.903325, 6, false, "4.90332"),
            (4.903325, 4, false, "4.903"),
            (0.0, 6, false, "0"),
            (-0.0, 6, false, "-0"),
            (0.0, 4, true, "+0"),
            (1.5e-7, 4, true, "+1.5e-07"),
            (123456.0, 4, false, "1.235e+05"),
            (12345.0, 6, false, "12345"),
            (0.0001, 3, false, "0.0001"),
            (0.00001234, 3, false, "1.23e-05"),
            (-2.5, 3, true, "-2.5"),
            (9.9995, 4, false, "9.999"),
            (9.99951, 4, false, "10"),
            (999999.5, 6, false, "1e+06"),
            (20.0, 6, false, "20"),
            (f64::NAN, 4, true, "+nan"),
            (f64::NEG_INFINITY, 4, false, "-inf"),
            (0.125, 2, false, "0.12"),
        ];
        for &(x, p, plus, want) in cases {
            assert_eq!(py_g(x, p, plus), want, "{x} .{p}g plus={plus}");
        }
        assert_eq!(py_float(1e-7), "1e-07");
        assert_eq!(py_float(-4.903325), "-4.903325");
        assert_eq!(py_float(1.0), "1.0");
    }

    #[test]
    fn strings_and_paths_as_python() {
        assert_eq!(py_repr_str("web_forse"), "'web_forse'");
        assert_eq!(py_repr_str("it's"), "\"it's\"");
        assert_eq!(py_repr_str("a'b\"c\\"), "'a\\'b\"c\\\\'");
        assert_eq!(py_path(Path::new("./a//b/./c.fmu")), "a/b/c.fmu");
        assert_eq!(py_path(Path::new("/tmp/x/")), "/tmp/x");
        assert_eq!(py_path(Path::new("//net/x")), "//net/x");
        assert_eq!(py_path(Path::new("")), ".");
        assert_eq!(py_path(Path::new("../a")), "../a");
    }

    #[test]
    fn fill_wraps_as_textwrap() {
        // textwrap.fill(t, width=20, initial_indent="  ", subsequent_indent="    ", break_on_hyphens=False)
        let t = "alpha beta-gamma delta epsilon zeta eta theta";
        assert_eq!(fill(t, 20, "  ", "    "), "  alpha beta-gamma\n    delta epsilon\n    zeta eta theta");
        let long = "abcdefghijklmnopqrstuvwxyz0123456789 x";
        assert_eq!(fill(long, 20, "  ", "    "), "  abcdefghijklmnopqr\n    stuvwxyz01234567\n    89 x");
        assert_eq!(fill("a  b\tc\n", 100, "  ", "    "), "  a  b    c");
        assert_eq!(fill("", 100, "  ", "    "), "");
    }

    #[test]
    fn close_matches_as_difflib() {
        // difflib.get_close_matches(word, possibilities) in Python 3.11 (n=3, cutoff=0.6)
        let contract = [
            "tension",
            "omega_u",
            "omega_r",
            "theta_u",
            "theta_r",
            "u_u",
            "u_r",
            "v_u",
            "v_r",
            "R_u",
            "R_r",
            "tension_0",
            "R_u0",
            "C_su",
            "C_u",
            "b_u",
        ];
        let m = |w: &str| get_close_matches(w, &contract, 3, 0.6);
        assert_eq!(m("tenson"), ["tension", "tension_0"]);
        assert_eq!(m("omega"), ["omega_u", "omega_r"]);
        assert_eq!(m("omegau"), ["omega_u", "omega_r"]);
        assert_eq!(m("thet_r"), ["theta_r", "theta_u"]);
        assert_eq!(m("R_U0"), ["R_u0"]);
        assert_eq!(m("Cs_u"), ["C_u", "C_su"]);
        assert_eq!(m("furlong"), Vec::<&str>::new());
        assert_eq!(get_close_matches("web_forse", &["web_force", "web_force_start"], 1, 0.6), ["web_force"]);
        assert_eq!(ratio(&['a', 'b', 'c', 'd'], &['b', 'c', 'd', 'e']), 0.75);
    }
}
