//! The operations, listed once: the order of the service's routes and of the command line's
//! subcommands, and the dispatch from a name known only at run time to an operation's type.

use super::decision;
use super::operation::Operation;
use super::ops;

/// Something done with an operation's type once its name is known only at run time: the
/// command line runs the subcommand the user named through one ([`visit`]), so that the list
/// below is the only place the operations are named.
pub trait Visitor {
    /// What the visit gives back.
    type Output;
    /// Does it for operation `O`.
    fn visit<O: Operation>(self) -> Self::Output;
}

/// What the service's document and the command line say of an operation beyond its handler:
/// its help, whether its answers carry the cache flag and the `x-cache` header, and the formats
/// it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationInfo {
    /// [`Operation::NAME`].
    pub name: &'static str,
    /// [`Operation::ABOUT`], trimmed.
    pub about: &'static str,
    /// [`Operation::CACHED`].
    pub cached: bool,
    /// Whether it draws SVG and tabulates CSV ([`Operation::renderers`] is `Some`).
    pub renders: bool,
    /// The schema name of its answer in the document.
    pub answer_schema: String,
}

impl OperationInfo {
    /// What is said of operation `O`.
    pub fn of<O: Operation>() -> Self
    where
        O::Answer: utoipa::ToSchema,
    {
        OperationInfo {
            name: O::NAME,
            about: O::ABOUT.trim(),
            cached: O::CACHED,
            renders: O::renderers().is_some(),
            answer_schema: <O::Answer as utoipa::ToSchema>::name().into_owned(),
        }
    }
}

/// Every operation, in the order of the service's routes and the command line's subcommands:
/// the one list that names them (an operation is its file under `ops/` or `decision/`, a line
/// here and in [`visit`], its handler and route in the service).
pub fn all() -> Vec<OperationInfo> {
    vec![
        OperationInfo::of::<ops::Simulate>(),
        OperationInfo::of::<ops::AccidentSpeed>(),
        OperationInfo::of::<ops::Sweep>(),
        OperationInfo::of::<decision::AccidentProbability>(),
        OperationInfo::of::<decision::CrossingProbability>(),
        OperationInfo::of::<decision::CharacteristicWind>(),
        OperationInfo::of::<decision::SpeedLimits>(),
    ]
}

/// What `visitor` does with the operation named `name` ([`Operation::NAME`]); `None` for a
/// name that is no operation's.
pub fn visit<V: Visitor>(name: &str, visitor: V) -> Option<V::Output> {
    Some(match name {
        n if n == ops::Simulate::NAME => visitor.visit::<ops::Simulate>(),
        n if n == ops::AccidentSpeed::NAME => visitor.visit::<ops::AccidentSpeed>(),
        n if n == ops::Sweep::NAME => visitor.visit::<ops::Sweep>(),
        n if n == decision::AccidentProbability::NAME => visitor.visit::<decision::AccidentProbability>(),
        n if n == decision::CrossingProbability::NAME => visitor.visit::<decision::CrossingProbability>(),
        n if n == decision::CharacteristicWind::NAME => visitor.visit::<decision::CharacteristicWind>(),
        n if n == decision::SpeedLimits::NAME => visitor.visit::<decision::SpeedLimits>(),
        _ => return None,
    })
}
