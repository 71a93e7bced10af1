//! The conformance suite on the fPC planner, in-process and loaded from its `cdylib`, on the
//! embedded basis and on the published human basis.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_conformance::{Options, Outcome, run};
use humotion_host::plugin::PlannerLibrary;
use humotion_sdk::{Planner, PlannerPlugin};
use humotion_tests::{artifacts, published_basis};

fn assert_conforms(planner: &mut dyn Planner) {
    let report = run(planner, &Options::default());
    assert!(report.failures.is_empty(), "conformance failures:\n{report}");
    // The fPC planner claims every property: nothing may be skipped.
    let skipped: Vec<_> = report.checks.iter().filter(|(_, o)| matches!(o, Outcome::Skipped(_))).collect();
    assert!(skipped.is_empty(), "the fPC planner skipped checks it claims: {skipped:?}");
}

#[test]
fn in_process_fpc_planner_conforms() {
    let mut planner = humotion_fpc::FpcPlanner::from_config("", ".".as_ref()).unwrap();
    assert_conforms(&mut planner);
}

#[test]
fn fpc_plugin_conforms_on_the_embedded_basis() {
    let mut planner =
        PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap().configure("", ".".as_ref()).unwrap();
    assert_conforms(&mut planner);
}

#[test]
fn fpc_plugin_conforms_on_the_published_basis() {
    let Some(basis) = published_basis() else { return };
    let params = format!("basis = {:?}", basis.display().to_string());
    let mut planner =
        PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap().configure(&params, ".".as_ref()).unwrap();
    assert_conforms(&mut planner);
}

/// A planner that interpolates linearly and validates nothing: the suite must catch it.
struct Careless;

impl Planner for Careless {
    fn describe(&self) -> humotion_sdk::PlannerInfo {
        humotion_sdk::PlannerInfo { name: "careless".into(), ..Default::default() }
    }

    fn plan(
        &mut self,
        request: &humotion_sdk::PlanRequest,
        output: &mut dyn humotion_sdk::SampleBuffer,
    ) -> Result<humotion_sdk::PlanReport, humotion_sdk::PlanError> {
        let n = request.sample_count().min(10_000);
        for (i, s) in output.allocate(n)?.iter_mut().enumerate() {
            s.t = request.sample_time(i, n);
            let u = s.t / request.duration;
            for d in 0..3 {
                s.position[d] =
                    request.start.position[d] + u * (request.goal.position[d] - request.start.position[d]);
            }
        }
        Ok(Default::default())
    }
}

#[test]
fn the_suite_catches_a_planner_that_breaks_its_promises() {
    let report = run(&mut Careless, &Options::default());
    // It claims nothing, so the claim-specific checks are skipped...
    assert!(report.checks.iter().any(|(_, o)| matches!(o, Outcome::Skipped(_))), "{report}");
    // ...but every planner owes the rejection of malformed requests.
    assert!(
        report.failures.iter().any(|(name, _)| name.contains("malformed requests")),
        "a planner that plans NaN requests must fail:\n{report}"
    );
}

#[test]
fn the_host_proxy_rejects_malformed_requests_before_a_plugin_sees_them() {
    // The misbehaving plugin validates nothing either, but behind the host's proxy the
    // malformed-request check passes: the host refuses them itself.
    let mut planner = PlannerLibrary::open(&artifacts().plugin("misbehaving"))
        .unwrap()
        .configure("", ".".as_ref())
        .unwrap();
    let report = run(&mut planner, &Options::default());
    assert!(!report.failures.iter().any(|(name, _)| name.contains("malformed")), "{report}");
}
