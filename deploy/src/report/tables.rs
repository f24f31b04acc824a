//! Experiments as data: a batch of runs over seeds ([`run_jobs`]), their results
//! as rows ([`Row`]) rendered by one writer to Markdown and CSV, and verdicts on
//! claims as values ([`Verdict`]), so nothing is found again by searching text.

use crate::report::sequential::Outcome;
use crate::ui::progress_bar;
use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One row of a results table: its CSV form is its serde form (field names as
/// the header), its Markdown form is [`Row::cells`] under [`Row::TITLES`].
pub trait Row: Serialize {
    /// Column titles of the Markdown table.
    const TITLES: &'static [&'static str];
    /// The cells as the Markdown table shows them.
    fn cells(&self) -> Vec<String>;
}

/// The rows as a Markdown table.
pub fn markdown<R: Row>(rows: &[R]) -> String {
    let mut md = format!("| {} |\n", R::TITLES.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(R::TITLES.len()));
    for r in rows {
        let _ = writeln!(md, "| {} |", r.cells().join(" | "));
    }
    md
}

/// The rows as CSV, with a header.
pub fn csv<R: Row>(rows: &[R]) -> anyhow::Result<String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).context("a results row")?;
    }
    let bytes = w.into_inner().context("the CSV buffer")?;
    String::from_utf8(bytes).context("CSV is UTF-8")
}

/// A verdict on one of the paper's claims (or any claim a report tests).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Verdict {
    /// Which claim, as the report numbers it (`1`, `2, whole run`, ...).
    pub claim: String,
    /// Whether our numbers support it.
    pub holds: bool,
    /// Holds, does not hold (contradicted, or no difference that matters), or undecided.
    pub outcome: Outcome,
    /// The seeds the verdict was reached with (none for a claim that no seed decides).
    pub seeds: Option<u32>,
    /// How the seeds were judged: `sequential` (rounds, a confidence
    /// sequence) or `fixed` (a number of seeds chosen beforehand).
    pub method: &'static str,
    /// Why, in a few words (empty when the section says it).
    pub reason: String,
}

impl Verdict {
    /// A verdict on `claim` that holds or is contradicted, judged once.
    pub fn new(claim: &str, holds: bool, reason: impl Into<String>) -> Self {
        let outcome = if holds {
            Outcome::Holds
        } else {
            Outcome::Contradicted
        };
        Self::settled(claim, outcome, None, "", reason)
    }

    /// A verdict on `claim` reached with `seeds` seeds by `method`.
    pub fn settled(
        claim: &str,
        outcome: Outcome,
        seeds: Option<u32>,
        method: &'static str,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            claim: claim.to_string(),
            holds: outcome == Outcome::Holds,
            outcome,
            seeds,
            method,
            reason: reason.into(),
        }
    }

    /// Its line in a report: `**Verdict (claim 1): holds.**`, with the seeds
    /// it took and the reason.
    pub fn line(&self) -> String {
        let words = match (self.seeds, self.outcome) {
            (None, Outcome::Holds) => "holds".to_string(),
            (None, _) => "does not hold".to_string(),
            (Some(n), Outcome::Undecided) => format!("undecided at {n} seeds"),
            (Some(n), o) => format!("{} at {n} seeds", o.words()),
        };
        if self.reason.is_empty() {
            format!("**Verdict (claim {}): {words}.**", self.claim)
        } else {
            format!(
                "**Verdict (claim {}): {words}** ({}).",
                self.claim, self.reason
            )
        }
    }
}

/// Writes `text` to `dir/name`, naming the file on failure.
pub fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `f` on every job, spread over the cores, with a progress bar counting
/// `what`; the results come back in the jobs' order, or the first error.
pub fn run_jobs<J: Sync, T: Send>(
    jobs: &[J],
    what: &str,
    f: impl Fn(&J) -> anyhow::Result<T> + Sync,
) -> anyhow::Result<Vec<T>> {
    let bar = progress_bar(jobs.len() as u64, what);
    let out = jobs
        .par_iter()
        .map(|j| {
            let r = f(j);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct R {
        name: &'static str,
        x: f64,
        y: Option<f64>,
    }

    impl Row for R {
        const TITLES: &'static [&'static str] = &["name", "x (m)", "y"];
        fn cells(&self) -> Vec<String> {
            vec![
                self.name.into(),
                format!("{:.1}", self.x),
                self.y.map_or("—".into(), |y| y.to_string()),
            ]
        }
    }

    #[test]
    fn one_set_of_rows_two_renderings() {
        let rows = [
            R {
                name: "a",
                x: 1.26,
                y: None,
            },
            R {
                name: "b",
                x: 2.0,
                y: Some(3.0),
            },
        ];
        assert_eq!(
            markdown(&rows),
            "| name | x (m) | y |\n|---|---|---|\n| a | 1.3 | — |\n| b | 2.0 | 3 |\n"
        );
        assert_eq!(csv(&rows).expect("csv"), "name,x,y\na,1.26,\nb,2.0,3.0\n");
        assert_eq!(
            Verdict::new("2", false, "fuzzy: lower").line(),
            "**Verdict (claim 2): does not hold** (fuzzy: lower)."
        );
        let doubled = run_jobs(&[1, 2, 3], "jobs", |j| Ok(j * 2)).expect("jobs");
        assert_eq!(doubled, vec![2, 4, 6]);
    }
}
