//! Which over-approximation each network of a plan gets: its own `method ... for`, else
//! the block's `method`, else [`DEFAULT_METHOD`].

use super::DEFAULT_METHOD;
use crate::check::model::Method as PlanMethod;
use crate::nn::bounds::Method;
use crate::plan::ReachPlan;

/// The engine's method for a plan's method (`None`: the default).
pub fn method_of(m: Option<PlanMethod>) -> Method {
    match m {
        None => DEFAULT_METHOD,
        Some(PlanMethod::Interval) => Method::Interval,
        Some(PlanMethod::Bernstein { degree }) => Method::Bernstein { degree },
        Some(PlanMethod::Taylor { order }) => Method::Taylor { order },
    }
}

/// One method per network of the plan, in the plan's numbering.
pub fn network_methods(plan: &ReachPlan) -> Vec<Method> {
    plan.networks.iter().map(|n| method_of(n.method.or(plan.settings.method))).collect()
}

/// The block's method, then every network whose own method differs from it:
/// `taylor(4)` or `taylor(4), mu: bernstein(3)` (the report's `tuning.method`).
pub fn label(plan: &ReachPlan) -> String {
    let block = method_of(plan.settings.method);
    let mut s = block.to_string();
    for (n, m) in plan.networks.iter().zip(network_methods(plan)) {
        if m != block {
            s.push_str(&format!(", {}: {m}", n.name));
        }
    }
    s
}
