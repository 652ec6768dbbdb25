//! A passive observer of a running team: it subscribes to the sensation like a robot
//! would, so a test can act at a precise moment of the episode (a tick, a robot
//! carrying objects) instead of after a wall-clock sleep. It can also misbehave on
//! purpose: publish commands on a robot's command service, and messages on the team
//! channel.

use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use protocol::ipc::{self as services};
use protocol::team::TeamMessage;
use protocol::{Namespace, Sensation};

pub struct Observer {
    // Field order matters: ports drop before their node.
    subscriber: Subscriber<ipc::Service, Sensation, ()>,
    pub node: Node<ipc::Service>,
    pub namespace: Namespace,
}

impl Observer {
    pub fn new(namespace: &str) -> Self {
        let namespace = Namespace::new(namespace).unwrap();
        let node = services::node(&namespace, &format!("{namespace}/observer")).unwrap();
        let subscriber = services::sensation_service(&node, &namespace)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        Self {
            subscriber,
            node,
            namespace,
        }
    }

    /// Sends `commands` on robot `robot`'s command service, as an impostor would, from
    /// one publisher that stays up for `linger` so that the world can take them in.
    /// Returns how many sends reached a subscriber.
    pub fn inject_commands(
        &self,
        robot: usize,
        commands: &[protocol::Command],
        linger: Duration,
    ) -> usize {
        self.inject_commands_and(robot, commands, || {}, linger)
    }

    /// As [`inject_commands`](Self::inject_commands), running `meanwhile` once every
    /// command is sent, while the impostor's publisher is still up.
    pub fn inject_commands_and(
        &self,
        robot: usize,
        commands: &[protocol::Command],
        meanwhile: impl FnOnce(),
        linger: Duration,
    ) -> usize {
        let publisher = services::command_service(&self.node, &self.namespace, robot)
            .unwrap()
            .publisher_builder()
            .create()
            .expect("robot's command service has room for a publisher");
        let notifier = services::command_event(&self.node, &self.namespace)
            .unwrap()
            .notifier_builder()
            .create()
            .unwrap();
        let mut delivered = 0;
        for command in commands {
            delivered += publisher.send_copy(*command).unwrap().min(1);
            notifier.notify().unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
        meanwhile();
        std::thread::sleep(linger);
        delivered
    }

    /// Publishes `messages` on the team channel (encoded as a robot would), from one
    /// publisher that stays up for `linger`. Returns how many reached a subscriber.
    pub fn inject_team(&self, messages: &[TeamMessage], linger: Duration) -> usize {
        self.inject_team_and(messages, || {}, linger)
    }

    /// As [`inject_team`](Self::inject_team), running `meanwhile` once every message is
    /// sent, while the publisher is still up (a subscriber can read a sample only while
    /// its publisher lives).
    pub fn inject_team_and(
        &self,
        messages: &[TeamMessage],
        meanwhile: impl FnOnce(),
        linger: Duration,
    ) -> usize {
        let publisher = services::team_publisher(&self.node, &self.namespace, "an observer")
            .expect("the team channel has room for an observer's publisher");
        let mut delivered = 0;
        for message in messages {
            let bytes = message.encode().expect("a message within the limits");
            let sample = publisher.loan_slice_uninit(bytes.len()).unwrap();
            delivered += sample.write_from_slice(&bytes).send().unwrap().min(1);
        }
        meanwhile();
        std::thread::sleep(linger);
        delivered
    }

    /// Waits until a sensation satisfies `condition`; panics after `timeout`.
    pub fn wait_for(&self, timeout: Duration, condition: impl Fn(&Sensation) -> bool) -> Sensation {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            while let Some(sample) = self.subscriber.receive().unwrap() {
                let sensation = *sample.payload();
                if condition(&sensation) {
                    return sensation;
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("the awaited moment did not come within {timeout:?}");
    }
}
