//! The MPI transport (cargo feature `mpi`): one rank per process, over rsmpi's world
//! communicator.

use crate::Transport;
use ::mpi::Count;
use ::mpi::datatype::{Partition, PartitionMut};
use ::mpi::environment::Universe;
use ::mpi::topology::SimpleCommunicator;
use ::mpi::traits::*;
use std::fmt;
use std::mem::ManuallyDrop;
use std::thread::ThreadId;

pub use ::mpi::Threading;

/// A [`Transport`] over MPI: this process is one rank of `MPI_COMM_WORLD`.
///
/// [`Transport::exchange`] is one `MPI_Alltoall` of the byte counts and one `MPI_Alltoallv` of
/// the bytes; [`Transport::all_gather`] is `MPI_Allgather` of the counts and `MPI_Allgatherv`.
/// The transport owns MPI: [`MpiTransport::initialize`] calls `MPI_Init_thread`, dropping the
/// transport calls `MPI_Finalize` (MPI can be initialised once per process; a second
/// `initialize` fails). Without `mpirun` the process is a world of one rank.
///
/// **Threads.** MPI is only ever called from the thread that initialised it, unless it was
/// initialised with [`Threading::Serialized`] or above: with [`Threading::Funneled`] (what
/// [`MpiTransport::initialize`] asks for) the solver's passes may run on rayon worker threads,
/// which never call MPI, while the step loop calls it from the initialising thread. A call from
/// another thread panics instead of breaking MPI's rule.
///
/// **Why it is [`Send`]** ([`sph_solver::Domain`] requires it). rsmpi's communicators are not
/// `Send`: `SimpleCommunicator` wraps a raw `MPI_Comm` handle (a pointer in Open MPI;
/// `mpi::topology::sealed::CommunicatorHandle` in rsmpi 0.8.2). So the transport stores none:
/// it keeps the [`Universe`] (which holds only the attached buffer and is `Send`) and takes the
/// world communicator, a constant handle (`SimpleCommunicator::world()`), for each call. The
/// thread check above keeps MPI's threading contract, which `Send` alone would not: the
/// transport may move between threads, but only calls MPI where the level allows. Calls are
/// never concurrent (they take `&mut self`, and there is one transport per process).
pub struct MpiTransport {
    /// Finalises MPI when dropped; `ManuallyDrop` so that a drop on a thread that must not call
    /// MPI can leave it alone.
    universe: ManuallyDrop<Universe>,
    threading: Threading,
    home: ThreadId,
    rank: usize,
    ranks: usize,
}

/// Why MPI could not be initialised.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MpiError {
    /// MPI was already initialised in this process (by another [`MpiTransport`] or by other
    /// code); it can be initialised only once.
    AlreadyInitialized,
    /// The MPI library provides a lower threading level than the one asked for.
    Threading {
        /// The level asked for.
        requested: Threading,
        /// The level the library provides.
        provided: Threading,
    },
}

impl fmt::Display for MpiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MpiError::AlreadyInitialized => write!(
                f,
                "MPI is already initialised in this process (it can be initialised only once)"
            ),
            MpiError::Threading {
                requested,
                provided,
            } => write!(
                f,
                "the MPI library provides the threading level {provided:?}, below the \
                 {requested:?} this program needs"
            ),
        }
    }
}

impl std::error::Error for MpiError {}

impl MpiTransport {
    /// Initialises MPI with [`Threading::Funneled`]: this thread calls MPI, rayon's workers
    /// never do.
    ///
    /// # Errors
    /// When MPI is already initialised, or the library cannot give that level.
    pub fn initialize() -> Result<Self, MpiError> {
        Self::with_threading(Threading::Funneled)
    }

    /// Initialises MPI asking for `threading`. With [`Threading::Serialized`] or above the
    /// transport may be called from any thread (never concurrently: its methods take
    /// `&mut self`); below it, only from this one.
    ///
    /// # Errors
    /// When MPI is already initialised, or the library provides less than `threading`.
    pub fn with_threading(threading: Threading) -> Result<Self, MpiError> {
        let (universe, provided) =
            ::mpi::initialize_with_threading(threading).ok_or(MpiError::AlreadyInitialized)?;
        if provided < threading {
            // Dropping `universe` finalises MPI: the process cannot use it any more, which is
            // what the error says.
            return Err(MpiError::Threading {
                requested: threading,
                provided,
            });
        }
        let world = universe.world();
        let (rank, ranks) = (world.rank(), world.size());
        Ok(MpiTransport {
            universe: ManuallyDrop::new(universe),
            threading: provided,
            home: std::thread::current().id(),
            rank: usize::try_from(rank).expect("MPI ranks are non-negative"),
            ranks: usize::try_from(ranks).expect("MPI sizes are positive"),
        })
    }

    /// The threading level the library provides.
    pub fn threading(&self) -> Threading {
        self.threading
    }

    /// The world communicator, after checking that this thread may call MPI.
    fn world(&self) -> SimpleCommunicator {
        if self.threading < Threading::Serialized {
            assert!(
                std::thread::current().id() == self.home,
                "MpiTransport called from a thread other than the one that initialised MPI \
                 (threading level {:?}; initialise with Threading::Serialized to call it from \
                 other threads)",
                self.threading
            );
        }
        self.universe.world()
    }
}

impl fmt::Debug for MpiTransport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MpiTransport")
            .field("rank", &self.rank)
            .field("ranks", &self.ranks)
            .field("threading", &self.threading)
            .finish_non_exhaustive()
    }
}

impl Drop for MpiTransport {
    fn drop(&mut self) {
        if std::thread::current().id() == self.home {
            // SAFETY: dropped once, here, and never used again.
            unsafe { ManuallyDrop::drop(&mut self.universe) };
        } else {
            // MPI_Finalize must run on the thread that initialised MPI: leave MPI
            // unfinalised (mpirun then reports the process) rather than break that rule.
            eprintln!(
                "warning: MpiTransport dropped on a thread other than the one that initialised \
                 MPI; MPI is not finalised"
            );
        }
    }
}

/// `len` as an MPI count, panicking beyond MPI's `int` range (2 GiB a message).
fn count(len: usize) -> Count {
    Count::try_from(len).unwrap_or_else(|_| {
        panic!("an MPI message of {len} bytes: more than MPI's int counts can address")
    })
}

/// The displacements of consecutive blocks of `counts` elements, and their total.
fn displacements(counts: &[Count]) -> (Vec<Count>, usize) {
    let mut total: Count = 0;
    let displs = counts
        .iter()
        .map(|&c| {
            let at = total;
            total = total.checked_add(c).unwrap_or_else(|| {
                panic!("MPI messages of more than 2 GiB in all: beyond MPI's int displacements")
            });
            at
        })
        .collect();
    (displs, total as usize)
}

/// `bytes` with one byte of padding after its `len` bytes, so that a slice of it never has
/// Rust's dangling pointer for empty slices: for `u8` that is address 1, which is Open MPI's
/// `MPI_IN_PLACE`, so an empty send buffer would mean "in place" and an empty receive buffer is
/// rejected (`MPI_ERR_ARG`).
fn padded(mut bytes: Vec<u8>) -> Vec<u8> {
    bytes.push(0);
    bytes
}

/// Cuts `bytes` into the blocks of `counts`.
fn split(bytes: &[u8], counts: &[Count], displs: &[Count]) -> Vec<Vec<u8>> {
    counts
        .iter()
        .zip(displs)
        .map(|(&c, &d)| bytes[d as usize..(d + c) as usize].to_vec())
        .collect()
}

impl Transport for MpiTransport {
    fn rank(&self) -> usize {
        self.rank
    }

    fn ranks(&self) -> usize {
        self.ranks
    }

    fn exchange(&mut self, mut outgoing: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(outgoing.len(), self.ranks, "one message per rank");
        let world = self.world();
        // This rank's own message stays here (count 0 to itself).
        let own = std::mem::take(&mut outgoing[self.rank]);
        let send_counts: Vec<Count> = outgoing.iter().map(|m| count(m.len())).collect();
        let mut recv_counts = vec![0 as Count; self.ranks];
        world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);

        let (send_displs, send_total) = displacements(&send_counts);
        let mut send = Vec::with_capacity(send_total + 1);
        for message in &outgoing {
            send.extend_from_slice(message);
        }
        drop(outgoing);
        let send = padded(send);
        let (recv_displs, recv_total) = displacements(&recv_counts);
        let mut recv = padded(vec![0u8; recv_total]);
        {
            let send = Partition::new(&send[..], &send_counts[..], &send_displs[..]);
            let mut recv = PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
            world.all_to_all_varcount_into(&send, &mut recv);
        }
        let mut incoming = split(&recv, &recv_counts, &recv_displs);
        incoming[self.rank] = own;
        incoming
    }

    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        let world = self.world();
        let mut counts = vec![0 as Count; self.ranks];
        let len = bytes.len();
        world.all_gather_into(&count(len), &mut counts[..]);
        let (displs, total) = displacements(&counts);
        let bytes = padded(bytes);
        let mut all = padded(vec![0u8; total]);
        {
            let mut all = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
            world.all_gather_varcount_into(&bytes[..len], &mut all);
        }
        split(&all, &counts, &displs)
    }
}

/// `MpiTransport` must stay `Send` ([`sph_solver::Domain`] needs it) without an `unsafe impl`.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<MpiTransport>();
};
