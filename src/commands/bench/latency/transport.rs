//! The five transports of the latency bench, each with both ends: the
//! "plant" end in the bench process and the "controller" end in a peer
//! process (the same executable, re-executed with hidden flags).
//!
//! The plant end sends a `PlantSample` on an absolute schedule and waits for
//! the `Command` answering it; the controller end answers every sample at
//! once. Both payloads travel as their own bytes (`#[repr(C)]`, no padding),
//! so the socket baselines move exactly what iceoryx2 moves. Times come from
//! CLOCK_MONOTONIC, one clock for both processes on one host, so one-way
//! latency is a subtraction.

use std::fmt::Debug;
use std::io::{Read, Write};
use std::net::UdpSocket;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use surfvib_plant::rt::clock::now_ns;
use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::wire::{Command, PlantSample, FLAG_FINAL, PROTOCOL_VERSION};

/// How long either end waits for the other before giving up.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest single sleep in a WaitSet before the timeout is looked at again.
const EVENT_SLICE: Duration = Duration::from_millis(50);

/// A way for two processes to exchange the payloads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 shared memory, both ends spinning on `receive`.
    IoxBusy,
    /// iceoryx2 shared memory, both ends asleep in a WaitSet until notified.
    IoxEvent,
    /// A Unix domain stream socket.
    Unix,
    /// UDP over the loopback interface.
    Udp,
    /// Modbus TCP on the loopback interface: the device's register bank
    /// and server at the bench end, a busy-polling PLC at the peer.
    Modbus,
}

pub const ALL: [Transport; 5] = [
    Transport::IoxBusy,
    Transport::IoxEvent,
    Transport::Unix,
    Transport::Udp,
    Transport::Modbus,
];

impl Transport {
    pub fn name(self) -> &'static str {
        match self {
            Transport::IoxBusy => "iceoryx2-busy",
            Transport::IoxEvent => "iceoryx2-event",
            Transport::Unix => "unix-socket",
            Transport::Udp => "udp-loopback",
            Transport::Modbus => "modbus-tcp",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Transport::IoxBusy => "iceoryx2 publish-subscribe, receivers busy-poll",
            Transport::IoxEvent => {
                "iceoryx2 publish-subscribe + event, receivers sleep in a WaitSet"
            }
            Transport::Unix => "Unix domain stream socket, blocking reads",
            Transport::Udp => "UDP datagrams on 127.0.0.1, blocking reads",
            Transport::Modbus => {
                "Modbus TCP on 127.0.0.1: the device's registers; the PLC polls them \
                 (function 4) back to back and writes setpoint and heartbeat (function 16)"
            }
        }
    }

    /// Whether a message carries its send time to the far end. Modbus
    /// registers do not: each end keeps its own times and the bench joins
    /// them by exchange number.
    pub fn carries_clocks(self) -> bool {
        self != Transport::Modbus
    }

    pub fn from_name(s: &str) -> Option<Transport> {
        ALL.into_iter().find(|t| t.name() == s)
    }
}

/// The wire payloads as bytes. Both are `#[repr(C)]` with only 4- and 8-byte
/// fields in an order that leaves no padding (shared::wire tests the sizes),
/// and every bit pattern is a valid value of them.
trait Pod: Copy + Default {}
impl Pod for PlantSample {}
impl Pod for Command {}

fn as_bytes<T: Pod>(v: &T) -> &[u8] {
    // SAFETY: T is a padding-free repr(C) payload (see `Pod`): all its bytes are initialised.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

fn from_bytes<T: Pod>(b: &[u8]) -> Result<T, String> {
    if b.len() != std::mem::size_of::<T>() {
        return Err(format!(
            "a {}-byte message where {} bytes were expected",
            b.len(),
            std::mem::size_of::<T>()
        ));
    }
    // SAFETY: the length matches and any bit pattern is a valid T (see `Pod`).
    Ok(unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<T>()) })
}

/// The plant end of a link.
pub trait PlantEnd {
    fn send(&mut self, s: &PlantSample) -> Result<(), String>;
    /// The next command; an error after [`PEER_TIMEOUT`].
    fn receive(&mut self) -> Result<Command, String>;
}

/// The controller end of a link.
pub trait ControllerEnd {
    /// The next sample; an error after [`PEER_TIMEOUT`].
    fn receive(&mut self) -> Result<PlantSample, String>;
    fn send(&mut self, c: &Command) -> Result<(), String>;
}

/// The sample the plant end sends for exchange `k` (`send_time_ns` is set
/// just before sending).
pub fn sample(k: u64, last: bool) -> PlantSample {
    PlantSample {
        protocol_version: PROTOCOL_VERSION,
        flags: if last { FLAG_FINAL } else { 0 },
        tick: k,
        sim_time_s: k as f64 * 1e-3,
        hook_load_n: 1.2e6,
        applied_amplitude_n: 20e3,
        applied_frequency_hz: 10.0,
        ..PlantSample::default()
    }
}

/// The controller end's answer to `s`.
pub fn answer(s: &PlantSample) -> Command {
    Command {
        protocol_version: PROTOCOL_VERSION,
        enable: 1,
        seq: s.tick + 1,
        answers_tick: s.tick,
        amplitude_n: s.applied_amplitude_n,
        frequency_hz: s.applied_frequency_hz,
        send_time_ns: 0,
        sample_send_time_ns: s.send_time_ns,
    }
}

fn ipc<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> String {
    move |e| format!("iceoryx2: {what}: {e:?}")
}

// ---- iceoryx2 ----

/// The node, ports and (event mode) notifier and listener of one end.
struct Iox<Tx: Debug + ZeroCopySend + 'static, Rx: Debug + ZeroCopySend + 'static> {
    _node: Node<ipc::Service>,
    tx: Publisher<ipc::Service, Tx, ()>,
    rx: Subscriber<ipc::Service, Rx, ()>,
    /// Event mode: notify after sending, sleep on the listener to receive.
    events: Option<(Notifier<ipc::Service>, Listener<ipc::Service>)>,
    /// True once the far end's ports (and listener) exist.
    peer_ready: Box<dyn Fn() -> bool>,
}

impl<Tx: Debug + Copy + ZeroCopySend + 'static, Rx: Debug + Copy + ZeroCopySend + 'static>
    Iox<Tx, Rx>
{
    fn open(
        instance: &Instance,
        role: &str,
        (tx, rx): (Service, Service),
        events: Option<(Service, Service)>,
    ) -> Result<Self, String> {
        let node = instance.node(role).map_err(ipc("node"))?;
        let tx_service = node
            .service_builder(&instance.service_name(tx))
            .publish_subscribe::<Tx>()
            .open_or_create()
            .map_err(ipc("sending service"))?;
        let rx_service = node
            .service_builder(&instance.service_name(rx))
            .publish_subscribe::<Rx>()
            .open_or_create()
            .map_err(ipc("receiving service"))?;
        let tx_port = tx_service
            .publisher_builder()
            .create()
            .map_err(ipc("publisher"))?;
        let rx_port = rx_service
            .subscriber_builder()
            .create()
            .map_err(ipc("subscriber"))?;
        let (events, notify_service) = match events {
            None => (None, None),
            Some((notify, listen)) => {
                let ns = node
                    .service_builder(&instance.service_name(notify))
                    .event()
                    .open_or_create()
                    .map_err(ipc("notifying event service"))?;
                let n = ns.notifier_builder().create().map_err(ipc("notifier"))?;
                let l = node
                    .service_builder(&instance.service_name(listen))
                    .event()
                    .open_or_create()
                    .map_err(ipc("listening event service"))?
                    .listener_builder()
                    .create()
                    .map_err(ipc("listener"))?;
                (Some((n, l)), Some(ns))
            }
        };
        let peer_ready = Box::new(move || {
            tx_service.dynamic_config().number_of_subscribers() > 0
                && rx_service.dynamic_config().number_of_publishers() > 0
                && notify_service
                    .as_ref()
                    .is_none_or(|ns| ns.dynamic_config().number_of_listeners() > 0)
        });
        Ok(Iox {
            _node: node,
            tx: tx_port,
            rx: rx_port,
            events,
            peer_ready,
        })
    }

    /// Runs `f` on this end; event mode attaches the listener to a WaitSet
    /// once, for the whole run, as the controller does.
    fn run<R>(&self, f: impl FnOnce(&mut IoxEnd<'_, Tx, Rx>) -> R) -> Result<R, String> {
        match &self.events {
            None => Ok(f(&mut IoxEnd {
                p: self,
                wait: None,
            })),
            Some((_, listener)) => {
                // Signals are the bench's own business, as in the controller.
                let ws = WaitSetBuilder::new()
                    .signal_handling_mode(SignalHandlingMode::Disabled)
                    .create::<ipc::Service>()
                    .map_err(ipc("WaitSet"))?;
                let guard = ws
                    .attach_notification(listener)
                    .map_err(ipc("attach the listener"))?;
                let mut end = IoxEnd {
                    p: self,
                    wait: Some((&ws, guard, listener)),
                };
                let r = f(&mut end);
                drop(end);
                Ok(r)
            }
        }
    }
}

type Wait<'a> = (
    &'a WaitSet<ipc::Service>,
    WaitSetGuard<'a, 'a, ipc::Service>,
    &'a Listener<ipc::Service>,
);

/// One end of an iceoryx2 link, ready to exchange.
struct IoxEnd<'a, Tx: Debug + ZeroCopySend + 'static, Rx: Debug + ZeroCopySend + 'static> {
    p: &'a Iox<Tx, Rx>,
    wait: Option<Wait<'a>>,
}

impl<Tx: Debug + Copy + ZeroCopySend + 'static, Rx: Debug + Copy + ZeroCopySend + 'static>
    IoxEnd<'_, Tx, Rx>
{
    fn send_value(&mut self, v: Tx) -> Result<(), String> {
        self.p.tx.send_copy(v).map_err(ipc("send"))?;
        if let Some((n, _)) = &self.p.events {
            n.notify().map_err(ipc("notify"))?;
        }
        Ok(())
    }

    fn receive_value(&mut self) -> Result<Rx, String> {
        let from = now_ns();
        let timeout = PEER_TIMEOUT.as_nanos() as u64;
        let mut spins: u32 = 0;
        loop {
            if let Some(s) = self.p.rx.receive().map_err(ipc("receive"))? {
                return Ok(*s);
            }
            match &self.wait {
                Some((ws, guard, listener)) => {
                    // A notification that came before we got here wakes the
                    // WaitSet at once; then the loop receives.
                    ws.wait_and_process_once_with_timeout(
                        |id| {
                            if id.has_event_from(guard) {
                                let _ = listener.try_wait(|_| {});
                            }
                            CallbackProgression::Continue
                        },
                        EVENT_SLICE,
                    )
                    .map_err(ipc("WaitSet wait"))?;
                }
                None => {
                    spins = spins.wrapping_add(1);
                    std::hint::spin_loop();
                    if spins % 4096 != 0 {
                        continue;
                    }
                }
            }
            if now_ns() - from > timeout {
                return Err(format!("no answer from the peer within {PEER_TIMEOUT:?}"));
            }
        }
    }
}

impl PlantEnd for IoxEnd<'_, PlantSample, Command> {
    fn send(&mut self, s: &PlantSample) -> Result<(), String> {
        self.send_value(*s)
    }
    fn receive(&mut self) -> Result<Command, String> {
        self.receive_value()
    }
}

impl ControllerEnd for IoxEnd<'_, Command, PlantSample> {
    fn receive(&mut self) -> Result<PlantSample, String> {
        self.receive_value()
    }
    fn send(&mut self, c: &Command) -> Result<(), String> {
        self.send_value(*c)
    }
}

fn iox_events(event: bool, plant: bool) -> Option<(Service, Service)> {
    match (event, plant) {
        (false, _) => None,
        (true, true) => Some((Service::SampleEvents, Service::CommandEvents)),
        (true, false) => Some((Service::CommandEvents, Service::SampleEvents)),
    }
}

// ---- sockets ----

struct Unix(UnixStream);

impl Unix {
    fn write<T: Pod>(&mut self, v: &T) -> Result<(), String> {
        self.0
            .write_all(as_bytes(v))
            .map_err(|e| format!("unix socket write: {e}"))
    }
    fn read<T: Pod>(&mut self) -> Result<T, String> {
        let mut buf = [0u8; 256];
        let n = std::mem::size_of::<T>();
        self.0
            .read_exact(&mut buf[..n])
            .map_err(|e| format!("unix socket read: {e}"))?;
        from_bytes(&buf[..n])
    }
}

impl PlantEnd for Unix {
    fn send(&mut self, s: &PlantSample) -> Result<(), String> {
        self.write(s)
    }
    fn receive(&mut self) -> Result<Command, String> {
        self.read()
    }
}

impl ControllerEnd for Unix {
    fn receive(&mut self) -> Result<PlantSample, String> {
        self.read()
    }
    fn send(&mut self, c: &Command) -> Result<(), String> {
        self.write(c)
    }
}

struct Udp(UdpSocket);

impl Udp {
    fn write<T: Pod>(&mut self, v: &T) -> Result<(), String> {
        self.0
            .send(as_bytes(v))
            .map(drop)
            .map_err(|e| format!("udp send: {e}"))
    }
    fn read<T: Pod>(&mut self) -> Result<T, String> {
        let mut buf = [0u8; 256];
        let n = self
            .0
            .recv(&mut buf)
            .map_err(|e| format!("udp receive: {e}"))?;
        from_bytes(&buf[..n])
    }
}

impl PlantEnd for Udp {
    fn send(&mut self, s: &PlantSample) -> Result<(), String> {
        self.write(s)
    }
    fn receive(&mut self) -> Result<Command, String> {
        self.read()
    }
}

impl ControllerEnd for Udp {
    fn receive(&mut self) -> Result<PlantSample, String> {
        self.read()
    }
    fn send(&mut self, c: &Command) -> Result<(), String> {
        self.write(c)
    }
}

// ---- setting up both ends ----

/// The plant end before the peer has connected: what to tell the peer and
/// how to finish the connection.
pub struct Listening {
    transport: Transport,
    /// `--peer-addr` for the peer: an instance id, a socket path or a port.
    pub address: String,
    state: ListenState,
}

enum ListenState {
    Iox(Box<Iox<PlantSample, Command>>, Instance),
    Unix(UnixListener, PathBuf),
    Udp(UdpSocket),
    Modbus(super::modbus::Device),
}

impl Listening {
    /// Opens the plant end of `transport` (iceoryx2 services under a fresh
    /// instance id, a socket in the temp directory, or a loopback port).
    pub fn open(transport: Transport) -> Result<Listening, String> {
        let (address, state) = match transport {
            Transport::IoxBusy | Transport::IoxEvent => {
                let instance = Instance::unique();
                let ports = Iox::open(
                    &instance,
                    "bench-plant",
                    (Service::Samples, Service::Commands),
                    iox_events(transport == Transport::IoxEvent, true),
                )?;
                (
                    instance.id().to_string(),
                    ListenState::Iox(Box::new(ports), instance),
                )
            }
            Transport::Unix => {
                let path = std::env::temp_dir().join(format!(
                    "surfvib-latency-{}-{:x}.sock",
                    std::process::id(),
                    now_ns() & 0xffff_ffff
                ));
                let l = UnixListener::bind(&path)
                    .map_err(|e| format!("unix socket {}: {e}", path.display()))?;
                (path.display().to_string(), ListenState::Unix(l, path))
            }
            Transport::Udp => {
                let s = UdpSocket::bind("127.0.0.1:0").map_err(|e| format!("udp bind: {e}"))?;
                let port = s.local_addr().map_err(|e| format!("udp: {e}"))?.port();
                (port.to_string(), ListenState::Udp(s))
            }
            Transport::Modbus => {
                let d = super::modbus::Device::open()?;
                (d.port().to_string(), ListenState::Modbus(d))
            }
        };
        Ok(Listening {
            transport,
            address,
            state,
        })
    }

    /// Waits (up to [`PEER_TIMEOUT`]) for the peer to connect, then runs
    /// `f` on the connected plant end.
    pub fn run<R>(self, f: impl FnOnce(&mut dyn PlantEnd) -> R) -> Result<R, String> {
        let deadline = now_ns() + PEER_TIMEOUT.as_nanos() as u64;
        let late = || now_ns() > deadline;
        let nap = || std::thread::sleep(Duration::from_millis(2));
        match self.state {
            ListenState::Iox(ports, instance) => {
                while !(ports.peer_ready)() {
                    if late() {
                        return Err(format!(
                            "{}: the peer did not open the services within {PEER_TIMEOUT:?}",
                            self.transport.name()
                        ));
                    }
                    nap();
                }
                let r = ports.run(|end| f(end));
                drop(ports);
                // Only our own instance: whatever a dead peer of it left behind.
                instance.remove_stale();
                r
            }
            ListenState::Unix(l, path) => {
                let accepted = l.set_nonblocking(true).and_then(|()| loop {
                    match l.accept() {
                        Ok((s, _)) => break Ok(s),
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && !late() => nap(),
                        Err(e) => break Err(e),
                    }
                });
                let _ = std::fs::remove_file(&path);
                let stream = accepted.map_err(|e| format!("unix socket accept: {e}"))?;
                stream
                    .set_nonblocking(false)
                    .and_then(|()| stream.set_read_timeout(Some(PEER_TIMEOUT)))
                    .map_err(|e| format!("unix: {e}"))?;
                Ok(f(&mut Unix(stream)))
            }
            ListenState::Udp(s) => {
                s.set_read_timeout(Some(PEER_TIMEOUT))
                    .map_err(|e| format!("udp: {e}"))?;
                let mut hello = [0u8; 8];
                let (_, peer) = s
                    .recv_from(&mut hello)
                    .map_err(|e| format!("udp: no hello from the peer: {e}"))?;
                s.connect(peer).map_err(|e| format!("udp connect: {e}"))?;
                Ok(f(&mut Udp(s)))
            }
            // The peer's first poll waits for sample 0: no hello needed.
            ListenState::Modbus(mut d) => Ok(f(&mut d)),
        }
    }
}

/// The controller end, in the peer process: connects to `address` and runs
/// `f` on the connected end.
pub fn connect<R>(
    transport: Transport,
    address: &str,
    f: impl FnOnce(&mut dyn ControllerEnd) -> R,
) -> Result<R, String> {
    match transport {
        Transport::IoxBusy | Transport::IoxEvent => {
            let instance = Instance::new(address).map_err(|e| e.to_string())?;
            let ports: Iox<Command, PlantSample> = Iox::open(
                &instance,
                "bench-controller",
                (Service::Commands, Service::Samples),
                iox_events(transport == Transport::IoxEvent, false),
            )?;
            ports.run(|end| f(end))
        }
        Transport::Unix => {
            let s = UnixStream::connect(address).map_err(|e| format!("unix {address}: {e}"))?;
            s.set_read_timeout(Some(PEER_TIMEOUT))
                .map_err(|e| format!("unix: {e}"))?;
            Ok(f(&mut Unix(s)))
        }
        Transport::Udp => {
            let s = UdpSocket::bind("127.0.0.1:0").map_err(|e| format!("udp bind: {e}"))?;
            s.connect(format!("127.0.0.1:{address}"))
                .map_err(|e| format!("udp connect to port {address}: {e}"))?;
            s.set_read_timeout(Some(PEER_TIMEOUT))
                .map_err(|e| format!("udp: {e}"))?;
            s.send(b"hello").map_err(|e| format!("udp hello: {e}"))?;
            Ok(f(&mut Udp(s)))
        }
        Transport::Modbus => Ok(f(&mut super::modbus::Plc::connect(address)?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payloads_survive_the_byte_round_trip() {
        let mut s = sample(7, true);
        s.send_time_ns = 123_456_789;
        let back: PlantSample = from_bytes(as_bytes(&s)).unwrap();
        assert_eq!(back, s);
        let c = answer(&s);
        assert_eq!(c.answers_tick, 7);
        assert_eq!(c.sample_send_time_ns, 123_456_789);
        let back: Command = from_bytes(as_bytes(&c)).unwrap();
        assert_eq!(back, c);
        assert!(from_bytes::<Command>(&[0u8; 3])
            .unwrap_err()
            .contains("3-byte"));
        for t in ALL {
            assert_eq!(Transport::from_name(t.name()), Some(t));
        }
    }
}
