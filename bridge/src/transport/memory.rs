//! Hosts inside one process, joined by queues: the relay's unit tests run
//! on it without a network. It is deterministic: a frame is in its peer's
//! queue when [`Outlet::send`] returns, and a host lapses only when
//! [`MemoryHub::lapse`] says so.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard, mpsc};
use std::time::Duration;

use super::{Delivery, HostTransport, Inlet, Outlet, TransportError};

/// The hosts of one in-process run.
#[derive(Clone, Default)]
pub struct MemoryHub(Arc<Mutex<Listeners>>);

#[derive(Default)]
struct Listeners {
    /// The queue of each host that listens.
    queues: BTreeMap<String, mpsc::Sender<Delivery>>,
    /// Lapsed hosts each listening host has not heard of yet.
    unheard: BTreeMap<String, Vec<String>>,
}

impl MemoryHub {
    /// Host `name`'s transport.
    pub fn host(&self, name: &str) -> MemoryTransport {
        MemoryTransport {
            hub: self.clone(),
            me: name.to_string(),
        }
    }

    /// Host `name` lapses, as if its bridge died: every other host that
    /// listens hears of it, and frames for it are refused.
    pub fn lapse(&self, name: &str) {
        let mut hosts = self.lock();
        hosts.queues.remove(name);
        for (host, unheard) in &mut hosts.unheard {
            if host != name {
                unheard.push(name.to_string());
            }
        }
    }

    fn lock(&self) -> MutexGuard<'_, Listeners> {
        // A test that panicked holding the lock leaves queues still sound.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// One host of a [`MemoryHub`].
pub struct MemoryTransport {
    hub: MemoryHub,
    me: String,
}

impl HostTransport for MemoryTransport {
    fn outlet(&self, to: &str) -> Result<Box<dyn Outlet>, TransportError> {
        Ok(Box::new(MemoryOutlet {
            hub: self.hub.clone(),
            from: self.me.clone(),
            to: to.to_string(),
        }))
    }

    fn inlet(&self) -> Result<Box<dyn Inlet>, TransportError> {
        let (tx, rx) = mpsc::channel();
        let mut hosts = self.hub.lock();
        hosts.queues.insert(self.me.clone(), tx);
        hosts.unheard.entry(self.me.clone()).or_default();
        Ok(Box::new(MemoryInlet {
            hub: self.hub.clone(),
            me: self.me.clone(),
            queue: rx,
        }))
    }
}

struct MemoryOutlet {
    hub: MemoryHub,
    from: String,
    to: String,
}

impl Outlet for MemoryOutlet {
    fn peer_listens(&self) -> bool {
        self.hub.lock().queues.contains_key(&self.to)
    }

    fn send(&self, frame: Vec<u8>) -> Result<(), TransportError> {
        let hosts = self.hub.lock();
        let queue = hosts
            .queues
            .get(&self.to)
            .ok_or_else(|| TransportError::NotListening(self.to.clone()))?;
        queue
            .send(Delivery {
                from: self.from.clone(),
                bytes: frame,
            })
            .map_err(|_| TransportError::NotListening(self.to.clone()))
    }
}

struct MemoryInlet {
    hub: MemoryHub,
    me: String,
    queue: mpsc::Receiver<Delivery>,
}

impl Inlet for MemoryInlet {
    fn next(&mut self, timeout: Duration) -> Result<Option<Delivery>, TransportError> {
        // The hub keeps a sender while this host listens: no disconnection
        // to tell apart from silence.
        Ok(self.queue.recv_timeout(timeout).ok())
    }

    fn lapsed(&mut self) -> Vec<String> {
        self.hub
            .lock()
            .unheard
            .get_mut(&self.me)
            .map(std::mem::take)
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_arrive_in_order_named_by_their_sender_and_lapses_are_heard() {
        let hub = MemoryHub::default();
        let (main, b) = (hub.host("main"), hub.host("b"));
        let to_main = b.outlet("main").unwrap();
        assert!(!to_main.peer_listens());
        assert!(to_main.send(vec![0]).is_err(), "nobody listens yet");
        let mut inlet = main.inlet().unwrap();
        assert!(to_main.peer_listens());
        for k in 1..=3 {
            to_main.send(vec![k]).unwrap();
        }
        let got: Vec<Delivery> = (0..3)
            .filter_map(|_| inlet.next(Duration::ZERO).unwrap())
            .collect();
        let want: Vec<Delivery> = (1..=3)
            .map(|k| Delivery {
                from: "b".into(),
                bytes: vec![k],
            })
            .collect();
        assert_eq!(got, want);
        assert_eq!(inlet.next(Duration::ZERO).unwrap(), None);
        hub.lapse("b");
        assert_eq!(inlet.lapsed(), ["b"]);
        assert!(inlet.lapsed().is_empty(), "a lapse is heard once");
    }
}
