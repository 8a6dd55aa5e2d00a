//! How a command ended, as its exit status: one rule for every command of the project
//! (`webtension` and `webtension-cosim`; README, "Exit status").
//!
//! | status | meaning |
//! |---|---|
//! | 0 | everything asked for was done |
//! | 1 | work was done, but not all of it succeeded: a run failed (the message is its FMU's), some runs of a study failed (their rows say why), or the cluster went away mid-study |
//! | 2 | refused before anything ran: a bad option or value, a file that is missing or unreadable, a study or plant refused (`check-plant`: the model does not meet the contract, so a run of it would be refused), a result table of another study |
//! | 130 | interrupted (Ctrl-C); what was done so far is kept |

/// Why a command did not end with status 0.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// Refused before anything ran (exit status 2).
    #[error("{0}")]
    Refused(String),
    /// Work was done but not all of it succeeded (exit status 1).
    #[error("{0}")]
    Failed(String),
    /// A coupled run that failed: an FMU's call, with its own message (exit status 1).
    #[error(transparent)]
    Run(#[from] crate::system::RunError),
    /// A run refused while setting it up: an option, the SSP, an FMU, the wiring (exit status 2).
    #[error(transparent)]
    Setup(#[from] crate::setup::SetupError),
    /// A study refused before any run (exit status 2).
    #[error(transparent)]
    Study(#[from] crate::study::StudyError),
}

impl CommandError {
    /// The exit status of the rule above.
    pub fn exit_status(&self) -> u8 {
        match self {
            CommandError::Refused(_) | CommandError::Setup(_) | CommandError::Study(_) => 2,
            CommandError::Failed(_) | CommandError::Run(_) => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refused_is_2_and_failed_is_1() {
        assert_eq!(CommandError::Refused("x".into()).exit_status(), 2);
        assert_eq!(CommandError::Failed("y".into()).exit_status(), 1);
        assert_eq!(CommandError::Failed("the message".into()).to_string(), "the message");
    }
}
