//! Which vehicles a `scentswarm host` runs: a list of ids (`--ids 0-49`), or
//! a share of the run's vehicles (`--share SLOT/K`) that an orchestrator can
//! hand out without naming ids: Docker Swarm's `{{.Task.Slot}}` (from 1), or
//! a Kubernetes StatefulSet's pod index (`--share-index INDEX/K`, from 0).
//! Share `s` of `K` takes every `K`-th of the run's vehicles in id order,
//! starting at its own: two shares of the same `K` never meet, the `K`
//! together take every vehicle, and a task started again with the same slot
//! takes the same vehicles again.

use std::collections::BTreeSet;

/// Vehicle ids, each once, in order.
pub type IdSet = BTreeSet<u32>;

/// Parses `0-49` or `0,3,8-11` into ids; the error names the bad part.
pub fn parse_ids(s: &str) -> Result<IdSet, String> {
    let mut ids = IdSet::new();
    for part in s.split(',').map(str::trim) {
        let num = |x: &str| {
            x.trim().parse::<u32>().map_err(|_| {
                format!("'{part}' is not an id or a range of ids (say 0-49 or 0,3,8-11)")
            })
        };
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => (num(part)?, num(part)?),
        };
        if lo > hi {
            return Err(format!("'{part}': the range goes down"));
        }
        if hi - lo >= 100_000 {
            return Err(format!("'{part}': more than 100000 vehicles"));
        }
        for id in lo..=hi {
            if !ids.insert(id) {
                return Err(format!("vehicle {id} is given twice"));
            }
        }
    }
    Ok(ids)
}

/// Ids as short ranges, `0-11, 14`.
pub fn span(ids: &IdSet) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut it = ids.iter().copied().peekable();
    while let Some(lo) = it.next() {
        let mut hi = lo;
        while it.peek() == Some(&(hi + 1)) {
            hi += 1;
            it.next();
        }
        parts.push(if lo == hi {
            lo.to_string()
        } else {
            format!("{lo}-{hi}")
        });
    }
    parts.join(", ")
}

/// One of `of` shares of a run's vehicles: the one at `index` (from 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Share {
    index: u32,
    of: u32,
}

/// Shares past this many are refused (a host each: far past any lab).
const MOST_SHARES: u32 = 100_000;

impl Share {
    /// `SLOT/K` with SLOT counted from 1, as Docker Swarm's `{{.Task.Slot}}`.
    pub fn parse_slot(s: &str) -> Result<Share, String> {
        let (slot, of) = Self::two(s, "SLOT/K")?;
        if slot == 0 || slot > of {
            return Err(format!(
                "'{s}': the slot counts from 1 to {of} (Docker Swarm's {{{{.Task.Slot}}}}; for an index from 0, give --share-index)"
            ));
        }
        Ok(Share {
            index: slot - 1,
            of,
        })
    }

    /// `INDEX/K` with INDEX counted from 0, as a StatefulSet's pod index.
    pub fn parse_index(s: &str) -> Result<Share, String> {
        let (index, of) = Self::two(s, "INDEX/K")?;
        if index >= of {
            return Err(format!("'{s}': the index counts from 0 to {}", of - 1));
        }
        Ok(Share { index, of })
    }

    fn two(s: &str, form: &str) -> Result<(u32, u32), String> {
        let bad = || format!("'{s}' is not a share: say {form}, e.g. 2/3");
        let (a, b) = s.trim().split_once('/').ok_or_else(bad)?;
        let a: u32 = a.trim().parse().map_err(|_| bad())?;
        let of: u32 = b.trim().parse().map_err(|_| bad())?;
        if of == 0 || of > MOST_SHARES {
            return Err(format!("'{s}': the number of shares is 1 to {MOST_SHARES}"));
        }
        Ok((a, of))
    }

    /// This share's vehicles among the run's: every `of`-th in id order,
    /// from the `index`-th.
    pub fn of_run(&self, run: &IdSet) -> IdSet {
        run.iter()
            .enumerate()
            .filter(|(p, _)| *p as u64 % u64::from(self.of) == u64::from(self.index))
            .map(|(_, &id)| id)
            .collect()
    }
}

impl std::fmt::Display for Share {
    /// As `--share` takes it: the slot from 1.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.of)
    }
}

/// The vehicles a host is given: ids, or a share of the run's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Vehicles {
    /// These ids (`--ids`).
    Ids(IdSet),
    /// A share of the run's vehicles (`--share`, `--share-index`).
    Share(Share),
}

impl Vehicles {
    /// The ids this host runs in a run of the vehicles `run`; refused in one
    /// sentence if one is no vehicle of the run, or if the share is empty.
    pub fn resolve(&self, run_name: &str, run: &IdSet) -> Result<IdSet, String> {
        match self {
            Vehicles::Ids(ids) => match ids.iter().find(|id| !run.contains(id)) {
                Some(bad) => Err(format!(
                    "--ids: run '{run_name}' has no vehicle {bad} (its vehicles: {})",
                    span(run)
                )),
                None => Ok(ids.clone()),
            },
            Vehicles::Share(share) => {
                let ids = share.of_run(run);
                if ids.is_empty() {
                    return Err(format!(
                        "--share {share}: run '{run_name}' has {} vehicles, so share {} of {} has none; give the run at most {} shares",
                        run.len(),
                        share.index + 1,
                        share.of,
                        run.len().max(1)
                    ));
                }
                Ok(ids)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_parse_as_ids_and_ranges_and_bad_ones_are_named() {
        assert_eq!(
            parse_ids("0-3,7").expect("ids"),
            IdSet::from([0, 1, 2, 3, 7])
        );
        assert_eq!(parse_ids(" 5 ").expect("ids"), IdSet::from([5]));
        for (bad, says) in [
            ("x", "'x' is not an id"),
            ("3-1", "'3-1': the range goes down"),
            ("1,1", "vehicle 1 is given twice"),
            ("0-4,2", "vehicle 2 is given twice"),
            ("-1", "'-1' is not an id"),
            ("0-200000", "more than 100000"),
        ] {
            let e = parse_ids(bad).expect_err(bad);
            assert!(e.contains(says), "{bad}: {e}");
        }
        assert_eq!(span(&IdSet::from([0, 1, 2, 5, 7, 8])), "0-2, 5, 7-8");
    }

    #[test]
    fn shares_of_one_count_take_every_vehicle_once() {
        let run: IdSet = (0..12).chain([20, 31]).collect();
        for of in 1..=15 {
            let mut seen = IdSet::new();
            for slot in 1..=of {
                let share = Share::parse_slot(&format!("{slot}/{of}")).expect("share");
                assert_eq!(
                    Share::parse_index(&format!("{}/{of}", slot - 1)).expect("index"),
                    share
                );
                for id in share.of_run(&run) {
                    assert!(seen.insert(id), "{id} in two shares of {of}");
                }
            }
            assert_eq!(seen, run, "the {of} shares take every vehicle");
        }
        let second = Share::parse_slot("2/3").expect("share");
        assert_eq!(second.of_run(&run), IdSet::from([1, 4, 7, 10, 31]));
        assert_eq!(second.to_string(), "2/3");
    }

    #[test]
    fn a_bad_share_or_an_empty_one_is_refused_in_words() {
        for (bad, says) in [
            ("0/3", "the slot counts from 1 to 3"),
            ("4/3", "the slot counts from 1 to 3"),
            ("2", "is not a share: say SLOT/K"),
            ("a/3", "is not a share"),
            ("1/0", "the number of shares is 1 to"),
            ("1/100001", "the number of shares is 1 to"),
        ] {
            let e = Share::parse_slot(bad).expect_err(bad);
            assert!(e.contains(says), "{bad}: {e}");
        }
        let e = Share::parse_index("3/3").expect_err("index 3 of 3");
        assert!(e.contains("the index counts from 0 to 2"), "{e}");
        let run: IdSet = (0..4).collect();
        let five = Vehicles::Share(Share::parse_slot("5/8").expect("share"));
        let e = five.resolve("demo", &run).expect_err("empty share");
        assert!(
            e.contains("run 'demo' has 4 vehicles, so share 5 of 8 has none"),
            "{e}"
        );
        let e = Vehicles::Ids(IdSet::from([2, 9]))
            .resolve("demo", &run)
            .expect_err("no vehicle 9");
        assert!(e.contains("has no vehicle 9 (its vehicles: 0-3)"), "{e}");
    }
}
