//! A deterministic, balanced share of a suite's cases for one of N jobs (a CI matrix): the
//! cases are dealt, the most expensive first, each to the job with the least expected cost
//! so far (ties to the lower job index; cases of equal cost in name order). Every case goes
//! to exactly one job, and the deal depends only on the cases, not on where it runs.

use super::config::Case;
use super::DEFAULT_DIFFUSOR_SPP;

/// A case's expected cost in samples: its camera samples (pixels × spp) plus one
/// diffusor's budget, at the reference's budget when `update` (what `--update` renders).
pub fn expected_cost(case: &Case, update: bool) -> u64 {
    let spp = u64::from(if update { case.reference_spp } else { case.spp });
    let pixels = u64::from(case.resolution[0]) * u64::from(case.resolution[1]);
    let diffusor_spp = u64::from(case.diffusor_spp.unwrap_or(DEFAULT_DIFFUSOR_SPP));
    let diffusor = if update {
        diffusor_spp * u64::from(case.reference_spp) / u64::from(case.spp.max(1))
    } else {
        diffusor_spp
    };
    pixels * spp + diffusor
}

/// The job (0-based, below `count`) each of `cases` goes to.
pub fn deal(cases: &[&Case], count: usize, update: bool) -> Vec<usize> {
    let count = count.max(1);
    let mut order: Vec<usize> = (0..cases.len()).collect();
    let cost = |i: usize| expected_cost(cases[i], update);
    order.sort_by(|&a, &b| {
        cost(b)
            .cmp(&cost(a))
            .then_with(|| cases[a].name.cmp(&cases[b].name))
    });
    let mut load = vec![0u64; count];
    let mut job = vec![0; cases.len()];
    for i in order {
        let j = (0..count).min_by_key(|&j| (load[j], j)).unwrap_or(0);
        load[j] += cost(i);
        job[i] = j;
    }
    job
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(name: &str, spp: u32) -> Case {
        Case {
            name: name.into(),
            scene: "builtin:room".into(),
            spp,
            resolution: [10, 10],
            seed: 1,
            reference_spp: spp * 4,
            operators: vec![],
            diffusor_spp: Some(1),
            max_depth: None,
        }
    }

    /// Costs (100 pixels × spp + 1) e 801, c 401, d 401, b 201, a 101, f 101 on 2 jobs, dealt
    /// in that order: e→0, c→1, d→1 (401 < 801), b→0 (802 > 801), a→1, f→1 (903 < 1002).
    #[test]
    fn largest_first_to_the_least_loaded_job() {
        let cases = [
            case("a", 1),
            case("b", 2),
            case("c", 4),
            case("d", 4),
            case("e", 8),
            case("f", 1),
        ];
        let refs: Vec<&Case> = cases.iter().collect();
        assert_eq!(deal(&refs, 2, false), vec![1, 0, 1, 1, 0, 1]);
    }
}
