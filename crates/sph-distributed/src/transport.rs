//! How ranks exchange bytes: the [`Transport`] trait and its in-process implementation.

use crate::SlabDomain;
use std::sync::mpsc::{Receiver, Sender, channel};

/// Moves bytes between ranks. Both methods are collective: every rank calls them in the same
/// order.
pub trait Transport: Send {
    /// This rank, `0..ranks()`.
    fn rank(&self) -> usize;

    /// The number of ranks.
    fn ranks(&self) -> usize;

    /// All-to-all: `outgoing[q]` goes to rank `q` (this rank's own entry comes back as it is);
    /// returns what every rank sent this one, indexed by sender.
    fn exchange(&mut self, outgoing: Vec<Vec<u8>>) -> Vec<Vec<u8>>;

    /// Every rank's `bytes`, in rank order. Default: one [`Transport::exchange`] of copies.
    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        let outgoing = vec![bytes; self.ranks()];
        self.exchange(outgoing)
    }
}

/// Ranks as threads of one process, one channel per ordered pair of ranks.
///
/// A rank whose thread ends (or panics) closes its channels: a rank waiting on it then panics
/// with a message naming it, instead of waiting forever.
#[derive(Debug)]
pub struct ThreadTransport {
    rank: usize,
    /// `to[q]`: the channel to rank `q` (`None` for this rank).
    to: Vec<Option<Sender<Vec<u8>>>>,
    /// `from[q]`: the channel from rank `q`.
    from: Vec<Option<Receiver<Vec<u8>>>>,
}

/// `ranks` connected [`ThreadTransport`]s, one per rank, in rank order.
pub fn thread_transports(ranks: usize) -> Vec<ThreadTransport> {
    let mut transports: Vec<ThreadTransport> = (0..ranks)
        .map(|rank| ThreadTransport {
            rank,
            to: (0..ranks).map(|_| None).collect(),
            from: (0..ranks).map(|_| None).collect(),
        })
        .collect();
    for sender in 0..ranks {
        for receiver in 0..ranks {
            if sender != receiver {
                let (tx, rx) = channel();
                transports[sender].to[receiver] = Some(tx);
                transports[receiver].from[sender] = Some(rx);
            }
        }
    }
    transports
}

impl Transport for ThreadTransport {
    fn rank(&self) -> usize {
        self.rank
    }

    fn ranks(&self) -> usize {
        self.to.len()
    }

    fn exchange(&mut self, outgoing: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(outgoing.len(), self.ranks(), "one message per rank");
        let mut own = Vec::new();
        for (q, bytes) in outgoing.into_iter().enumerate() {
            match &self.to[q] {
                // Unbounded channels: sending never blocks, so every rank sends first, then
                // receives, and no order of ranks can deadlock.
                Some(to) => to
                    .send(bytes)
                    .unwrap_or_else(|_| panic!("rank {q} has stopped")),
                None => own = bytes,
            }
        }
        (0..self.ranks())
            .map(|q| match &self.from[q] {
                Some(from) => from
                    .recv()
                    .unwrap_or_else(|_| panic!("rank {q} has stopped")),
                None => std::mem::take(&mut own),
            })
            .collect()
    }
}

/// Runs `work` on `ranks` threads, each with its rank's [`SlabDomain`], and returns every
/// rank's result in rank order. The threads are plain threads, not rayon tasks (a rank blocked
/// on a message inside the shared pool could starve the rank it waits for); the solver's
/// passes still run on the shared rayon pool.
///
/// # Panics
/// When a rank panics (the others then stop at their next exchange).
pub fn run_on_threads<R, F>(ranks: usize, work: F) -> Vec<R>
where
    R: Send,
    F: Fn(SlabDomain<ThreadTransport>) -> R + Sync,
{
    let work = &work;
    std::thread::scope(|scope| {
        let handles: Vec<_> = thread_transports(ranks)
            .into_iter()
            .map(|transport| {
                std::thread::Builder::new()
                    .name(format!("rank {}", transport.rank()))
                    .spawn_scoped(scope, move || work(SlabDomain::new(transport)))
                    .expect("a thread per rank")
            })
            .collect();
        handles
            .into_iter()
            .enumerate()
            .map(|(rank, handle)| {
                handle
                    .join()
                    .unwrap_or_else(|_| panic!("rank {rank} panicked"))
            })
            .collect()
    })
}
