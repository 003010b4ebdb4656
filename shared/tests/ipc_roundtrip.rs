//! The contract works over real iceoryx2 shared memory: a sample and a
//! command make the round trip, and two instances do not see each other.

use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::wire::{Command, PlantSample, PROTOCOL_VERSION};

#[test]
fn sample_and_command_round_trip_within_one_instance_only() {
    let a = Instance::new(&format!("t{}a", std::process::id())).unwrap();
    let b = Instance::new(&format!("t{}b", std::process::id())).unwrap();
    let node_a = a.node("test").unwrap();
    let node_b = b.node("test").unwrap();

    let samples_a = node_a
        .service_builder(&a.service_name(Service::Samples))
        .publish_subscribe::<PlantSample>()
        .open_or_create()
        .unwrap();
    let samples_b = node_b
        .service_builder(&b.service_name(Service::Samples))
        .publish_subscribe::<PlantSample>()
        .open_or_create()
        .unwrap();
    let publisher = samples_a.publisher_builder().create().unwrap();
    let sub_a = samples_a.subscriber_builder().create().unwrap();
    let sub_b = samples_b.subscriber_builder().create().unwrap();

    let sent = PlantSample {
        protocol_version: PROTOCOL_VERSION,
        tick: 42,
        hook_load_n: 182e3,
        ..PlantSample::default()
    };
    publisher.send_copy(sent).unwrap();
    let got = sub_a.receive().unwrap().expect("a sample arrives");
    assert_eq!(*got, sent);
    assert!(
        sub_b.receive().unwrap().is_none(),
        "instance b saw instance a's sample"
    );

    let commands = node_a
        .service_builder(&a.service_name(Service::Commands))
        .publish_subscribe::<Command>()
        .open_or_create()
        .unwrap();
    let cmd_pub = commands.publisher_builder().create().unwrap();
    let cmd_sub = commands.subscriber_builder().create().unwrap();
    let cmd = Command {
        protocol_version: PROTOCOL_VERSION,
        enable: 1,
        seq: 1,
        answers_tick: 42,
        amplitude_n: 20e3,
        frequency_hz: 10.0,
        ..Command::default()
    };
    cmd_pub.send_copy(cmd).unwrap();
    assert_eq!(*cmd_sub.receive().unwrap().unwrap(), cmd);

    // Leave no shared-memory files of these test instances behind.
    drop((publisher, sub_a, sub_b, cmd_pub, cmd_sub));
    drop((samples_a, samples_b, commands, node_a, node_b));
    for inst in [&a, &b] {
        let prefix = format!("surfvib_{}_", inst.id());
        for entry in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}
