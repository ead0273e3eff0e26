//! A scenario that passed validation, by type.

use super::*;

/// A [`Scenario`] that passed [`Scenario::validate`]: the only input from
/// which a model ([`ValidScenario::build_model`]) or a simulation
/// ([`FromScenario::from_scenario`](crate::FromScenario::from_scenario)) is built. Its fields can no longer
/// change (they are private; read them through `Deref`), so building from
/// it cannot meet an out-of-range value.
///
/// ```
/// use snake_core::Simulation;
/// use snake_scenario::{FromScenario, Scenario};
///
/// let valid = Scenario::paper().into_valid("paper").unwrap();
/// assert_eq!(valid.robot.links, 5); // fields read through Deref
/// assert_eq!(valid.links(), 5); // the link count as an unsigned number
/// let sim = Simulation::from_scenario(&valid).unwrap();
/// assert_eq!(sim.time(), 0.0);
///
/// let mut bad = Scenario::paper();
/// bad.robot.links = 1;
/// let e = bad.into_valid("test").unwrap_err();
/// assert!(e.to_string().contains("robot.links"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ValidScenario {
    scenario: Scenario,
}

impl Scenario {
    /// Validates the scenario (`source_name` appears in the error) and
    /// returns it as a [`ValidScenario`].
    pub fn into_valid(self, source_name: &str) -> Result<ValidScenario, ScenarioError> {
        self.validate(source_name)?;
        // The robot is built here once, so that building the model from the
        // valid scenario cannot fail (the dense matrices are built lazily:
        // this is cheap).
        Robot::new(self.robot_params()).map_err(|e| ScenarioError::Invalid {
            source_name: source_name.into(),
            key: "robot".into(),
            value: format!("{:?}", self.robot),
            reason: e.to_string(),
        })?;
        Ok(ValidScenario { scenario: self })
    }

    /// A validated copy of the scenario (see [`Scenario::into_valid`]).
    pub fn to_valid(&self, source_name: &str) -> Result<ValidScenario, ScenarioError> {
        self.clone().into_valid(source_name)
    }
}

impl ValidScenario {
    /// The scenario, to change and validate again.
    pub fn into_inner(self) -> Scenario {
        self.scenario
    }

    /// The number of links n (2 ≤ n ≤ [`MAX_LINKS`]).
    pub fn links(&self) -> usize {
        self.scenario.robot_params().links
    }

    /// The model this scenario describes (builds the constant matrices on
    /// first use).
    pub fn build_model(&self) -> SnakeModel {
        let robot = match Robot::new(self.scenario.robot_params()) {
            Ok(robot) => robot,
            // `into_valid` built the same robot from the same (private,
            // unchangeable) fields.
            Err(e) => unreachable!("a valid scenario has a valid robot: {e}"),
        };
        self.scenario.model_with(robot)
    }
}

impl std::ops::Deref for ValidScenario {
    type Target = Scenario;
    fn deref(&self) -> &Scenario {
        &self.scenario
    }
}

impl AsRef<Scenario> for ValidScenario {
    fn as_ref(&self) -> &Scenario {
        &self.scenario
    }
}

impl TryFrom<Scenario> for ValidScenario {
    type Error = ScenarioError;
    /// [`Scenario::into_valid`] with the source name "scenario".
    fn try_from(scenario: Scenario) -> Result<ValidScenario, ScenarioError> {
        scenario.into_valid("scenario")
    }
}
