//! Helpers shared by the subcommands: scenario selection and outcomes.

use anyhow::{bail, Context, Result};
use pkm_harness::agreement::Check;
use pkm_harness::scenario::Scenario;
use std::path::{Path, PathBuf};

/// How a command ended when it did not hit bad input.
pub enum Outcome {
    /// Everything it checked passed (or it checked nothing).
    Passed,
    /// At least one check failed.
    Failed,
}

/// Folder of the fitted paper machines written by `cargo xtask calibrate`.
pub const FITTED_DIR: &str = "scenarios/fitted";

/// The bundled scenarios: every `scenarios/*.toml`, sorted by name.
pub fn bundled() -> Result<Vec<PathBuf>> {
    let dir = Path::new("scenarios");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the bundled scenarios", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Resolves `--scenario` arguments: a path, a bundled scenario's name (`3rrr`), or a glob
/// (`scenarios/*rrr.toml`). No argument means every bundled scenario.
pub fn resolve(args: &[String]) -> Result<Vec<PathBuf>> {
    if args.is_empty() {
        return bundled();
    }
    let mut out = Vec::new();
    for a in args {
        if a.contains(['*', '?', '[']) {
            let mut hits: Vec<PathBuf> = glob_paths(a)?;
            if hits.is_empty() {
                bail!("--scenario {a}: the pattern matches no file");
            }
            hits.sort();
            out.extend(hits);
        } else {
            let p = PathBuf::from(a);
            if p.is_file() {
                out.push(p);
            } else {
                let named = Path::new("scenarios").join(format!("{a}.toml"));
                if named.is_file() {
                    out.push(named);
                } else {
                    bail!("--scenario {a}: no such file, and no bundled scenario of that name");
                }
            }
        }
    }
    Ok(out)
}

/// Minimal glob over one directory level: `dir/pattern` with `*` and `?` in the file name.
fn glob_paths(pattern: &str) -> Result<Vec<PathBuf>> {
    let p = Path::new(pattern);
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = p
        .file_name()
        .and_then(|n| n.to_str())
        .context("glob: no file-name part")?;
    if dir.to_string_lossy().contains(['*', '?', '[']) {
        bail!("--scenario {pattern}: wildcards are allowed in the file name only");
    }
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("{}", dir.display()))? {
        let e = e?;
        if let Some(n) = e.file_name().to_str() {
            if wildcard(name.as_bytes(), n.as_bytes()) {
                out.push(e.path());
            }
        }
    }
    Ok(out)
}

fn wildcard(p: &[u8], s: &[u8]) -> bool {
    match (p.first(), s.first()) {
        (None, None) => true,
        (Some(b'*'), _) => wildcard(&p[1..], s) || (!s.is_empty() && wildcard(p, &s[1..])),
        (Some(b'?'), Some(_)) => wildcard(&p[1..], &s[1..]),
        (Some(a), Some(b)) if a == b => wildcard(&p[1..], &s[1..]),
        _ => false,
    }
}

/// Loads the scenarios named by `--scenario` arguments (see [`resolve`]).
pub fn load(args: &[String]) -> Result<Vec<Scenario>> {
    resolve(args)?
        .iter()
        .map(|p| Scenario::from_file(p).map_err(anyhow::Error::from))
        .collect()
}

/// Prints one line per check (verdict, scenario, name, value, tolerance, detail); whether all
/// passed.
pub fn print_checks(checks: &[Check]) -> bool {
    let mut ok = true;
    for c in checks {
        let pass = c.passed();
        ok &= pass;
        println!(
            "  [{}] {} {}: {:.3e} (tol {:.1e}{}) — {}",
            if pass { "pass" } else { "FAIL" },
            c.scenario,
            c.name,
            c.value,
            c.tolerance,
            if c.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", c.unit)
            },
            c.detail
        );
    }
    ok
}
