//! The FMUs' log messages: the `fmi` crate hands every message of an FMU's logger callback
//! to the `log` crate, with the instance name as target. The master keeps, per thread (an
//! FMU logs on the thread that called it), the last warning or error of each instance, so
//! that a failed call says why it failed, as the FMPy harness does.

use std::cell::RefCell;
use std::collections::BTreeMap;

thread_local! {
    static LAST: RefCell<BTreeMap<String, String>> = const { RefCell::new(BTreeMap::new()) };
}

struct Keeper;

impl log::Log for Keeper {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, record: &log::Record) {
        if record.level() <= log::Level::Warn && record.module_path() == Some("logger") {
            let msg = record.args().to_string();
            LAST.with(|l| {
                l.borrow_mut().insert(record.target().to_string(), msg);
            });
        }
    }
    fn flush(&self) {}
}

static KEEPER: Keeper = Keeper;

/// Installs the keeper as the process's logger (once; a logger set before stays).
pub fn install() {
    if log::set_logger(&KEEPER).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
}

/// The last warning or error of `instance` on this thread, if any.
pub fn last(instance: &str) -> Option<String> {
    LAST.with(|l| l.borrow().get(instance).cloned())
}

/// Forgets the messages of `instance` on this thread.
pub fn clear(instance: &str) {
    LAST.with(|l| {
        l.borrow_mut().remove(instance);
    });
}
