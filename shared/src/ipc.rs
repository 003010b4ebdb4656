//! iceoryx2 set-up shared by every surfvib process: the configuration (set in
//! code, so no config file is looked up and nothing warns about a missing
//! one), per-run isolation, service names, and stale-resource clean-up.
//! Two keys differ from iceoryx2's defaults: `global.root-path`
//! ([`ROOT_DIR`], on a tmpfs) and `global.prefix` (per instance).
//!
//! Isolation: every run has an instance id; it becomes the iceoryx2
//! `global.prefix` *and* part of each service name, so two runs (or two
//! parallel tests) never open each other's shared memory.
//!
//! Access: iceoryx2 0.10 (built without its `dev_permissions` feature)
//! creates the service segments 0600 and its static files 0400, but the
//! per-prefix global management segment (`*.global_mgmt`, a node counter)
//! world-readable and writable (0666, not configurable); [`Instance::node`]
//! takes it back to 0600 right after creating the node. See
//! docs/reliability.md for what that does and does not protect.

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCreationFailure, NodeView};
use iceoryx2::prelude::*;

/// Where iceoryx2 puts POSIX shared memory on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// iceoryx2's root path for surfvib: its static files (service
/// descriptions, node details and tags), which it fsyncs one by one when a
/// process opens its services. Its default, /tmp/iceoryx2/, is on a disk on
/// many machines, where those fsyncs made about 10 ms of each run's
/// start-up; /dev/shm is a tmpfs on every Linux. Every process of a run,
/// external controllers included, must use the same root path.
pub const ROOT_DIR: &str = "/dev/shm/surfvib-iceoryx2/";

/// The sleeps of a loop that polls for a peer process (a service to
/// appear, a controller to connect, the settings to arrive): short at first,
/// because at a run's start the peer comes within a few milliseconds and
/// each sleep is start-up time, then doubling up to `max`, so a peer that
/// takes minutes costs few wake-ups.
#[derive(Debug, Clone)]
pub struct Backoff {
    next: std::time::Duration,
    max: std::time::Duration,
}

impl Backoff {
    /// First sleep of every backoff.
    pub const FIRST: std::time::Duration = std::time::Duration::from_micros(50);

    /// Sleeps of [`Backoff::FIRST`], doubling up to `max`.
    pub fn up_to(max: std::time::Duration) -> Backoff {
        Backoff {
            next: Self::FIRST.min(max),
            max,
        }
    }

    /// The next sleep (what [`Backoff::sleep`] would sleep), and doubles it.
    pub fn step(&mut self) -> std::time::Duration {
        let now = self.next;
        self.next = (self.next * 2).min(self.max);
        now
    }

    /// Sleeps the next step.
    pub fn sleep(&mut self) {
        std::thread::sleep(self.step());
    }
}

/// Longest instance id accepted (it becomes part of file names).
pub const MAX_INSTANCE_LEN: usize = 40;

/// Why an instance id was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceError {
    /// Empty, too long, or with characters other than [A-Za-z0-9_-].
    #[error(
        "instance id {0:?} is not allowed: use 1 to {MAX_INSTANCE_LEN} characters from A-Z a-z 0-9 _ -"
    )]
    Invalid(String),
}

/// A run's identity on the machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Instance {
    id: String,
}

impl Instance {
    /// Checks and wraps an instance id.
    pub fn new(id: &str) -> Result<Instance, InstanceError> {
        let ok = !id.is_empty()
            && id.len() <= MAX_INSTANCE_LEN
            && id
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if ok {
            Ok(Instance { id: id.to_string() })
        } else {
            Err(InstanceError::Invalid(id.to_string()))
        }
    }

    /// A fresh id from the process id and the clock: unique on one machine.
    pub fn unique() -> Instance {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Instance {
            id: format!("r{}x{:x}", std::process::id(), nanos & 0xffff_ffff),
        }
    }

    pub fn id(&self) -> &str {
        &self.id
    }

    /// The instance's iceoryx2 `global.prefix`, `surfvib_<id>_`: it begins
    /// the name of every file of the instance in /dev/shm.
    pub fn prefix(&self) -> String {
        format!("surfvib_{}_", self.id)
    }

    /// The iceoryx2 configuration of this instance: the defaults with
    /// [`ROOT_DIR`] and the instance's prefix.
    pub fn config(&self) -> Config {
        let mut config = Config::default();
        config.global.set_root_path(
            &ROOT_DIR
                .try_into()
                .expect("ROOT_DIR is a valid absolute path"),
        );
        let prefix = self.prefix();
        config.global.prefix = prefix
            .as_str()
            .try_into()
            .expect("an instance id makes a valid file-name prefix");
        config
    }

    /// Name of one of the run's services.
    pub fn service_name(&self, service: Service) -> ServiceName {
        format!("surfvib/{}/{}", self.id, service.suffix())
            .as_str()
            .try_into()
            .expect("instance ids make valid service names")
    }

    /// The name of a node of `role` (e.g. "plant" -> "surfvib-plant").
    pub fn node_name(role: &str) -> String {
        format!("surfvib-{role}")
    }

    /// A node of this instance, named after its role (e.g. "plant").
    pub fn node(&self, role: &str) -> Result<Node<ipc::Service>, NodeCreationFailure> {
        // Clean up what a crashed earlier run with the same id left behind,
        // so opening services never waits on a dead peer.
        self.remove_stale();
        NodeBuilder::new()
            .name(
                &Self::node_name(role)
                    .as_str()
                    .try_into()
                    .expect("role names are valid node names"),
            )
            .config(&self.config())
            // The processes handle signals themselves (the launcher stops them).
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .inspect(|_| {
                self.restrict_shm();
            })
    }

    /// Takes group and other permissions off this instance's files in
    /// /dev/shm (iceoryx2 makes the global management segment 0666); returns
    /// how many files were changed. Files of another owner are left alone
    /// (chmod fails on them).
    pub fn restrict_shm(&self) -> usize {
        use std::os::unix::fs::PermissionsExt;
        let prefix = self.prefix();
        let Ok(dir) = std::fs::read_dir(SHM_DIR) else {
            return 0;
        };
        let mut changed = 0;
        for entry in dir.flatten() {
            if !entry.file_name().to_string_lossy().starts_with(&prefix) {
                continue;
            }
            let Ok(meta) = entry.metadata() else { continue };
            let mode = meta.permissions().mode();
            if mode & 0o077 != 0 {
                let owner_only = std::fs::Permissions::from_mode(mode & 0o700);
                if std::fs::set_permissions(entry.path(), owner_only).is_ok() {
                    changed += 1;
                }
            }
        }
        changed
    }

    /// Removes the resources of dead nodes of this instance; returns how many
    /// dead nodes were cleaned.
    pub fn remove_stale(&self) -> usize {
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(&self.config(), |state| {
            if let NodeState::<ipc::Service>::Dead(view) = state {
                if view.try_remove_stale_resources().is_ok() {
                    cleaned += 1;
                }
            }
            CallbackProgression::Continue
        });
        cleaned
    }

    /// When a process of a run ends: removes what dead nodes of the instance left and, once no
    /// node of the instance is alive, the instance's files in /dev/shm (iceoryx2
    /// leaves a small `*.global_mgmt` file per prefix). Returns the number of
    /// files removed.
    pub fn release_shared_memory(&self) -> usize {
        self.remove_stale();
        let mut alive = 0;
        let _ = Node::<ipc::Service>::list(&self.config(), |state| {
            if let NodeState::<ipc::Service>::Alive(_) = state {
                alive += 1;
            }
            CallbackProgression::Continue
        });
        if alive > 0 {
            return 0;
        }
        let prefix = self.prefix();
        let Ok(dir) = std::fs::read_dir("/dev/shm") else {
            return 0;
        };
        let mut removed = 0;
        for entry in dir.flatten() {
            let name = entry.file_name();
            let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
                continue;
            };
            // iceoryx2 puts a 40-hex-digit hash right after the prefix; checking
            // it keeps instance "a" from matching the files of instance "a_b".
            let hashed = rest.len() > 41
                && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit)
                && rest.as_bytes()[40] == b'_';
            if hashed && std::fs::remove_file(entry.path()).is_ok() {
                removed += 1;
            }
        }
        removed
    }

    /// The live nodes of this instance (after [`Instance::remove_stale`],
    /// only processes that still run), as "name (pid N)": a run that uses
    /// this instance now, for the message that refuses a second one.
    pub fn live_node_names(&self) -> Vec<String> {
        self.live_node_names_but(None)
    }

    /// [`Instance::live_node_names`] without the nodes of `role` (`None`:
    /// all of them).
    pub fn live_node_names_but(&self, role: Option<&str>) -> Vec<String> {
        let skipped = role.map(Self::node_name);
        let mut live = Vec::new();
        let _ = Node::<ipc::Service>::list(&self.config(), |state| {
            if let NodeState::<ipc::Service>::Alive(view) = state {
                let name = view
                    .details()
                    .as_ref()
                    .map_or("unnamed".to_string(), |d| d.name().to_string());
                if skipped.as_ref() == Some(&name) {
                    return CallbackProgression::Continue;
                }
                match view.id().pid::<ipc::Service>() {
                    Ok(pid) => live.push(format!("{name} (pid {})", pid.value())),
                    Err(_) => live.push(name),
                }
            }
            CallbackProgression::Continue
        });
        live.sort();
        live
    }

    /// The payload type name (`#[type_name]`, e.g. `surfvib_PlantSample_v1`)
    /// of an existing publish-subscribe service of this instance: what a
    /// peer built with another layout created, for the message that names
    /// both. None if the service does not exist or is not publish-subscribe.
    pub fn payload_type_of(&self, service: Service) -> Option<String> {
        use iceoryx2::service::Service as _;
        let name = self.service_name(service);
        let mut found = None;
        let _ = ipc::Service::list(&self.config(), |details| {
            let s = &details.static_details;
            if s.name() == &name {
                if let iceoryx2::service::static_config::messaging_pattern::MessagingPattern::PublishSubscribe(p) =
                    s.messaging_pattern()
                {
                    found = Some(p.message_type_details().payload.type_name().to_string());
                }
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        found
    }

    /// Live nodes of this instance with the given role, or None when it
    /// cannot tell: the listing failed, or a node's state or details could
    /// not be read (out of file descriptors, say), so that node may be one.
    /// A controller uses it before calling the plant gone.
    pub fn live_nodes_checked(&self, role: &str) -> Option<usize> {
        let wanted = format!("surfvib-{role}");
        let mut n = 0;
        let mut unknown = false;
        let listed = Node::<ipc::Service>::list(&self.config(), |state| {
            match state {
                NodeState::<ipc::Service>::Alive(view) => match view.details() {
                    Some(d) if d.name().as_str() == wanted => n += 1,
                    Some(_) => {}
                    None => unknown = true,
                },
                NodeState::<ipc::Service>::Dead(_) => {}
                _ => unknown = true,
            }
            CallbackProgression::Continue
        });
        match (n, listed.is_ok() && !unknown) {
            (0, false) => None,
            (n, _) => Some(n),
        }
    }

    /// Number of live nodes of this instance with the given role.
    pub fn live_nodes(&self, role: &str) -> usize {
        let wanted = format!("surfvib-{role}");
        let mut n = 0;
        let _ = Node::<ipc::Service>::list(&self.config(), |state| {
            if let NodeState::<ipc::Service>::Alive(view) = state {
                if view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str() == wanted)
                {
                    n += 1;
                }
            }
            CallbackProgression::Continue
        });
        n
    }
}

/// The services of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Service {
    /// Plant -> controllers: [`crate::wire::PlantSample`].
    Samples,
    /// Plant -> controllers: an event after each sample (for event-driven controllers).
    SampleEvents,
    /// Controllers -> plant: [`crate::wire::Command`].
    Commands,
    /// Plant -> recorders, scorers: [`crate::wire::GroundTruth`].
    GroundTruth,
    /// Plant -> controllers: [`crate::wire::PlantSettings`], the newest kept
    /// as history for controllers that connect later.
    Settings,
    /// Controllers -> plant: an event after each command. Only the
    /// event-driven variant of `surfvib bench latency` waits on it; the
    /// plant polls its commands once per tick.
    CommandEvents,
}

impl Service {
    fn suffix(self) -> &'static str {
        match self {
            Service::Samples => "plant/samples",
            Service::SampleEvents => "plant/sample_events",
            Service::Commands => "controller/commands",
            Service::GroundTruth => "plant/ground_truth",
            Service::Settings => "plant/settings",
            Service::CommandEvents => "controller/command_events",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instance_ids_are_checked() {
        assert!(Instance::new("run-1_A").is_ok());
        for bad in ["", "a/b", "a b", "ü", &"x".repeat(MAX_INSTANCE_LEN + 1)] {
            let e = Instance::new(bad).unwrap_err();
            assert!(e.to_string().contains("not allowed"), "{e}");
        }
        let u = Instance::unique();
        assert!(
            Instance::new(u.id()).is_ok(),
            "unique id {} is valid",
            u.id()
        );
    }

    #[test]
    fn a_backoff_doubles_from_50_us_up_to_its_cap() {
        use std::time::Duration;
        let mut b = Backoff::up_to(Duration::from_millis(1));
        let steps: Vec<u128> = (0..7).map(|_| b.step().as_micros()).collect();
        assert_eq!(steps, [50, 100, 200, 400, 800, 1000, 1000]);
        assert_eq!(
            Backoff::up_to(Duration::from_micros(10)).step().as_micros(),
            10
        );
    }

    #[test]
    fn every_instance_keeps_its_static_files_under_the_root_dir() {
        let a = Instance::new("a").unwrap();
        assert_eq!(a.config().global.root_path().as_str(), ROOT_DIR);
    }

    #[test]
    fn instances_differ_in_prefix_and_names() {
        let a = Instance::new("a").unwrap();
        let b = Instance::new("b").unwrap();
        assert_ne!(a.config().global.prefix, b.config().global.prefix);
        assert_ne!(
            a.service_name(Service::Samples),
            b.service_name(Service::Samples)
        );
    }
}
