//! The pipeline a config describes, built: the mapping, the retargeter that applies it, and
//! which armature bones it drives. `rigmap run`, `rigmap check` and the tests build it the
//! same way.

use crate::config::Config;
use crate::mapping::{self, Mapping};
use crate::retarget::{Plan, Retargeter};

pub struct Pipeline {
    pub mapping: Mapping,
    pub retargeter: Retargeter,
    /// `driven[i]`: armature bone `i` has a human bone.
    pub driven: Vec<bool>,
}

impl Pipeline {
    pub fn new(config: &Config) -> Pipeline {
        let mapping = mapping::map(
            &config.armature,
            config.profile.skeleton(),
            &config.mapping,
            &config.choices,
        );
        let plan = Plan::new(
            &config.armature,
            &mapping,
            &config.retarget,
            &config.bone_options,
        );
        let driven = mapping.human_bones().iter().map(Option::is_some).collect();
        Pipeline {
            mapping,
            retargeter: Retargeter::new(plan),
            driven,
        }
    }
}
