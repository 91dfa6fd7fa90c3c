//! The messages between the ranks of a distributed run, as words (`u64`; floats by their
//! bits, so nothing is rounded on the way). One exchange primitive carries every
//! pattern the ranks need; a communicator may serve the others with its own collectives.
//!
//! Two communicators: [`Threads`], ranks as threads of one process (what the tests of
//! the decomposition use, with no MPI installed), and, with the cargo feature `mpi`,
//! `Mpi` over an MPI world (`mpirun -np N riser run SCENE`).

use std::sync::{Arc, Condvar, Mutex};

/// A group of ranks that exchange words. Every rank calls each method in the same
/// order (they are collective).
pub trait Comm {
    /// This rank, 0..size.
    fn rank(&self) -> usize;
    /// The number of ranks.
    fn size(&self) -> usize;
    /// Sends `outgoing[r]` to rank r (one list per rank, this one's included) and
    /// returns what each rank sent here, by rank.
    fn exchange(&self, outgoing: Vec<Vec<u64>>) -> Vec<Vec<u64>>;

    /// [`Comm::exchange`] where both sides know the lengths: the next `send_counts[r]`
    /// words of `send` go to rank r, and rank r's words fill the next
    /// `receive_counts[r]` of `receive` (no lists built, no lengths sent; for the gas's
    /// large halo and transpose messages).
    fn exchange_known(&self, send: &[u64], send_counts: &[usize], receive: &mut [u64], receive_counts: &[usize]) {
        let mut at = 0;
        let outgoing = send_counts
            .iter()
            .map(|&n| {
                at += n;
                send[at - n..at].to_vec()
            })
            .collect();
        let mut at = 0;
        for (words, &n) in self.exchange(outgoing).iter().zip(receive_counts) {
            assert_eq!(words.len(), n, "exchange_known: the lengths both sides expect");
            receive[at..at + n].copy_from_slice(words);
            at += n;
        }
    }

    /// The bitwise OR of every rank's `word`.
    fn or(&self, word: u64) -> u64 {
        self.exchange(vec![vec![word]; self.size()]).iter().fold(0, |acc, w| acc | w[0])
    }

    /// Every rank's `words`, by rank, on every rank.
    fn all_gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
        self.exchange(vec![words; self.size()])
    }

    /// Every rank's `words`, one after another in rank order, into `into` (a buffer
    /// kept between calls: no lists built, no fresh pages for large messages).
    fn all_gather_into(&self, words: &[u64], into: &mut Vec<u64>) {
        into.clear();
        for theirs in self.all_gather(words.to_vec()) {
            into.extend(theirs);
        }
    }

    /// Every rank's `words`, by rank, on rank 0 (empty elsewhere).
    fn gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
        let mut outgoing = vec![Vec::new(); self.size()];
        outgoing[0] = words;
        let received = self.exchange(outgoing);
        if self.rank() == 0 {
            received
        } else {
            Vec::new()
        }
    }

    /// Rank 0's `words` on every rank (the others' argument is ignored).
    fn broadcast(&self, words: Vec<u64>) -> Vec<u64> {
        let outgoing = if self.rank() == 0 { vec![words; self.size()] } else { vec![Vec::new(); self.size()] };
        self.exchange(outgoing).swap_remove(0)
    }
}

/// Text as words (its length first), for messages such as a stop's reason or a path.
#[must_use]
pub fn text_words(text: &str) -> Vec<u64> {
    let bytes = text.as_bytes();
    let mut words = vec![bytes.len() as u64];
    words.extend(bytes.chunks(8).map(|c| {
        let mut b = [0u8; 8];
        b[..c.len()].copy_from_slice(c);
        u64::from_le_bytes(b)
    }));
    words
}

/// The text of [`text_words`].
#[must_use]
pub fn words_text(words: &[u64]) -> String {
    let Some((&len, rest)) = words.split_first() else { return String::new() };
    let bytes: Vec<u8> = rest.iter().flat_map(|w| w.to_le_bytes()).take(len as usize).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Ranks as threads of one process: each holds one of these, made by [`Threads::group`].
#[derive(Debug)]
pub struct Threads {
    rank: usize,
    size: usize,
    shared: Arc<Mailboxes>,
}

#[derive(Debug)]
struct Mailboxes {
    /// `boxes[from][to]`.
    boxes: Mutex<Vec<Vec<Vec<u64>>>>,
    barrier: Gate,
}

/// A barrier that a panicking rank breaks: the ranks waiting at it, and any that
/// arrive later, panic too, so a failing rank fails its group rather than leaving the
/// others waiting for ever.
#[derive(Debug)]
struct Gate {
    size: usize,
    state: Mutex<GateState>,
    opened: Condvar,
}

#[derive(Debug, Default)]
struct GateState {
    /// Ranks arrived in this round.
    arrived: usize,
    round: u64,
    /// Whether a rank has panicked.
    broken: bool,
}

impl Gate {
    fn wait(&self) {
        let broken = "another rank of the group panicked";
        let mut state = self.state.lock().expect(broken);
        assert!(!state.broken, "{broken}");
        state.arrived += 1;
        if state.arrived == self.size {
            (state.arrived, state.round) = (0, state.round + 1);
            self.opened.notify_all();
            return;
        }
        let round = state.round;
        while state.round == round {
            assert!(!state.broken, "{broken}");
            state = self.opened.wait(state).expect(broken);
        }
    }

    fn break_open(&self) {
        if let Ok(mut state) = self.state.lock() {
            state.broken = true;
        }
        self.opened.notify_all();
    }
}

impl Threads {
    /// One communicator per rank, for `size` ranks.
    #[must_use]
    pub fn group(size: usize) -> Vec<Self> {
        let barrier = Gate { size, state: Mutex::default(), opened: Condvar::new() };
        let shared = Arc::new(Mailboxes { boxes: Mutex::new(vec![vec![Vec::new(); size]; size]), barrier });
        (0..size).map(|rank| Self { rank, size, shared: Arc::clone(&shared) }).collect()
    }
}

impl Drop for Threads {
    fn drop(&mut self) {
        // A rank's communicator is dropped as its thread unwinds.
        if std::thread::panicking() {
            self.shared.barrier.break_open();
        }
    }
}

impl Comm for Threads {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(&self, outgoing: Vec<Vec<u64>>) -> Vec<Vec<u64>> {
        assert_eq!(outgoing.len(), self.size(), "one list per rank");
        self.shared.boxes.lock().expect("no rank panicked")[self.rank] = outgoing;
        self.shared.barrier.wait();
        let received = {
            let mut boxes = self.shared.boxes.lock().expect("no rank panicked");
            boxes.iter_mut().map(|from| std::mem::take(&mut from[self.rank])).collect()
        };
        // Nobody writes the next round before everyone has read this one.
        self.shared.barrier.wait();
        received
    }
}

#[cfg(feature = "mpi")]
pub use over_mpi::{initialize, Mpi};

/// This process's rank as the MPI launcher gives it (0 when not launched by one): read
/// from the environment, so it is known before MPI starts and without the feature.
#[must_use]
pub fn launched_rank() -> Option<usize> {
    ["OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"]
        .iter()
        .find_map(|v| std::env::var(v).ok())
        .and_then(|r| r.parse().ok())
}

/// The ranks of the MPI world, when this build has MPI and `initialize` started it.
#[must_use]
pub fn world() -> Option<Box<dyn Comm>> {
    #[cfg(feature = "mpi")]
    if mpi::environment::is_initialized() {
        return Some(Box::new(Mpi::new(mpi::topology::SimpleCommunicator::world())));
    }
    None
}

#[cfg(feature = "mpi")]
mod over_mpi {
    use super::Comm;
    use mpi::collective::SystemOperation;
    use mpi::datatype::{Partition, PartitionMut};
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use mpi::Count;

    /// Starts MPI when an MPI launcher started this process (`mpirun`), for calls
    /// from one thread at a time (the run's driver thread, not `main`'s); keep the
    /// universe until the end (dropping it finalises MPI).
    #[must_use]
    pub fn initialize() -> Option<mpi::environment::Universe> {
        super::launched_rank()?;
        mpi::initialize_with_threading(mpi::Threading::Serialized).map(|(universe, _)| universe)
    }

    /// The ranks of an MPI world.
    pub struct Mpi {
        world: SimpleCommunicator,
    }

    impl Mpi {
        /// The world of an initialised MPI universe.
        #[must_use]
        pub fn new(world: SimpleCommunicator) -> Self {
            Self { world }
        }

        /// Every rank's `words` in rank order into `into`; returns each rank's count.
        fn all_gather_counted(&self, words: &[u64], into: &mut Vec<u64>) -> Vec<Count> {
            let count = words.len() as Count;
            let mut counts = vec![0 as Count; self.size()];
            self.world.all_gather_into(&count, &mut counts[..]);
            let at = offsets(&counts);
            // Truncated or grown, not cleared: what MPI overwrites need not be zeroed first.
            let total = counts.iter().map(|&c| c as usize).sum();
            into.truncate(total);
            into.resize(total, 0);
            let mut receive = PartitionMut::new(&mut into[..], &counts[..], &at[..]);
            self.world.all_gather_varcount_into(words, &mut receive);
            counts
        }
    }

    fn offsets(counts: &[Count]) -> Vec<Count> {
        counts
            .iter()
            .scan(0, |acc, &c| {
                let at = *acc;
                *acc += c;
                Some(at)
            })
            .collect()
    }

    fn split(flat: &[u64], counts: &[Count]) -> Vec<Vec<u64>> {
        let mut at = 0;
        counts
            .iter()
            .map(|&c| {
                let part = flat[at..at + c as usize].to_vec();
                at += c as usize;
                part
            })
            .collect()
    }

    impl Comm for Mpi {
        fn rank(&self) -> usize {
            self.world.rank() as usize
        }

        fn size(&self) -> usize {
            self.world.size() as usize
        }

        fn exchange(&self, outgoing: Vec<Vec<u64>>) -> Vec<Vec<u64>> {
            let send_counts: Vec<Count> = outgoing.iter().map(|o| o.len() as Count).collect();
            let mut receive_counts = vec![0 as Count; self.size()];
            self.world.all_to_all_into(&send_counts[..], &mut receive_counts[..]);
            let flat: Vec<u64> = outgoing.concat();
            let send_offsets = offsets(&send_counts);
            let receive_offsets = offsets(&receive_counts);
            let mut received = vec![0u64; receive_counts.iter().map(|&c| c as usize).sum()];
            {
                let send = Partition::new(&flat[..], &send_counts[..], &send_offsets[..]);
                let mut receive = PartitionMut::new(&mut received[..], &receive_counts[..], &receive_offsets[..]);
                self.world.all_to_all_varcount_into(&send, &mut receive);
            }
            split(&received, &receive_counts)
        }

        fn exchange_known(&self, send: &[u64], send_counts: &[usize], receive: &mut [u64], receive_counts: &[usize]) {
            let send_counts: Vec<Count> = send_counts.iter().map(|&n| n as Count).collect();
            let receive_counts: Vec<Count> = receive_counts.iter().map(|&n| n as Count).collect();
            let (send_offsets, receive_offsets) = (offsets(&send_counts), offsets(&receive_counts));
            let send = Partition::new(send, &send_counts[..], &send_offsets[..]);
            let mut receive = PartitionMut::new(receive, &receive_counts[..], &receive_offsets[..]);
            self.world.all_to_all_varcount_into(&send, &mut receive);
        }

        fn or(&self, word: u64) -> u64 {
            let mut all = 0u64;
            self.world.all_reduce_into(&word, &mut all, SystemOperation::bitwise_or());
            all
        }

        fn all_gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
            let mut flat = Vec::new();
            let counts = self.all_gather_counted(&words, &mut flat);
            split(&flat, &counts)
        }

        fn all_gather_into(&self, words: &[u64], into: &mut Vec<u64>) {
            self.all_gather_counted(words, into);
        }

        fn gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
            let root = self.world.process_at_rank(0);
            let count = words.len() as Count;
            if self.rank() == 0 {
                let mut counts = vec![0 as Count; self.size()];
                root.gather_into_root(&count, &mut counts[..]);
                let at = offsets(&counts);
                let mut flat = vec![0u64; counts.iter().map(|&c| c as usize).sum()];
                {
                    let mut receive = PartitionMut::new(&mut flat[..], &counts[..], &at[..]);
                    root.gather_varcount_into_root(&words[..], &mut receive);
                }
                split(&flat, &counts)
            } else {
                root.gather_into(&count);
                root.gather_varcount_into(&words[..]);
                Vec::new()
            }
        }

        fn broadcast(&self, words: Vec<u64>) -> Vec<u64> {
            let root = self.world.process_at_rank(0);
            let mut count = words.len() as u64;
            root.broadcast_into(&mut count);
            let mut buffer = if self.rank() == 0 { words } else { vec![0u64; count as usize] };
            root.broadcast_into(&mut buffer[..]);
            buffer
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `rank` on each of `size` ranks as threads: each one's outcome, by rank (an
    /// error where it panicked).
    fn on_ranks<T: Send>(size: usize, rank: impl Fn(Threads) -> T + Sync) -> Vec<std::thread::Result<T>> {
        let rank = &rank;
        std::thread::scope(|s| {
            let handles: Vec<_> = Threads::group(size).into_iter().map(|c| s.spawn(move || rank(c))).collect();
            handles.into_iter().map(|h| h.join()).collect()
        })
    }

    /// A rank that panics fails its group: the others, waiting at the next exchange,
    /// panic too instead of waiting for ever.
    #[test]
    fn a_panicking_rank_fails_the_others() {
        let outcomes = on_ranks(3, |c| {
            c.or(1);
            assert!(c.rank() != 1, "rank 1 fails between two exchanges");
            c.or(2)
        });
        assert!(outcomes.iter().all(Result::is_err), "every rank ends, and none passes");
    }

    /// Each pattern delivers what was sent, from and to the right ranks.
    #[test]
    fn threads_deliver_by_rank() {
        let results: Vec<_> = on_ranks(3, |c| {
            let r = c.rank() as u64;
            let got = c.exchange((0..3).map(|to| vec![10 * r + to]).collect());
            let or = c.or(1 << r);
            let all = c.all_gather(vec![r; r as usize]);
            let mut flat = vec![7];
            c.all_gather_into(&vec![r; r as usize], &mut flat);
            assert_eq!(flat, [1, 2, 2], "every rank's words in rank order, and only those");
            let root = c.gather(vec![r + 100]);
            let text = words_text(&c.broadcast(text_words(if r == 0 { "from rank zero" } else { "" })));
            (got, or, all, root, text)
        })
        .into_iter()
        .map(Result::unwrap)
        .collect();
        for (r, (got, or, all, root, text)) in results.into_iter().enumerate() {
            assert_eq!(got, (0..3).map(|from| vec![10 * from + r as u64]).collect::<Vec<_>>());
            assert_eq!(or, 0b111);
            assert_eq!(all, vec![vec![], vec![1], vec![2, 2]]);
            assert_eq!(root, if r == 0 { vec![vec![100], vec![101], vec![102]] } else { vec![] });
            assert_eq!(text, "from rank zero");
        }
    }
}

/// A communicator that counts the wall time spent in its calls (waiting for the other
/// ranks included) and the words it sends to other ranks: what `riser bench` reports as
/// the communication share.
pub struct Timed {
    inner: Box<dyn Comm>,
    time: std::cell::Cell<std::time::Duration>,
    words: std::cell::Cell<u64>,
}

impl Timed {
    #[must_use]
    pub fn new(inner: Box<dyn Comm>) -> Self {
        Self { inner, time: std::cell::Cell::default(), words: std::cell::Cell::default() }
    }

    /// Time in calls and words sent elsewhere since the last reset.
    #[must_use]
    pub fn spent(&self) -> (std::time::Duration, u64) {
        (self.time.get(), self.words.get())
    }

    pub fn reset(&self) {
        self.time.set(std::time::Duration::ZERO);
        self.words.set(0);
    }

    fn timed<T>(&self, words: u64, call: impl FnOnce(&dyn Comm) -> T) -> T {
        let start = std::time::Instant::now();
        let result = call(self.inner.as_ref());
        self.time.set(self.time.get() + start.elapsed());
        self.words.set(self.words.get() + words);
        result
    }
}

impl Comm for Timed {
    fn rank(&self) -> usize {
        self.inner.rank()
    }
    fn size(&self) -> usize {
        self.inner.size()
    }
    fn exchange(&self, outgoing: Vec<Vec<u64>>) -> Vec<Vec<u64>> {
        let me = self.rank();
        let words = outgoing.iter().enumerate().filter(|(r, _)| *r != me).map(|(_, w)| w.len() as u64).sum();
        self.timed(words, |c| c.exchange(outgoing))
    }
    fn exchange_known(&self, send: &[u64], send_counts: &[usize], receive: &mut [u64], receive_counts: &[usize]) {
        let me = self.rank();
        let words = send_counts.iter().enumerate().filter(|(r, _)| *r != me).map(|(_, &n)| n as u64).sum();
        self.timed(words, |c| c.exchange_known(send, send_counts, receive, receive_counts));
    }
    fn or(&self, word: u64) -> u64 {
        self.timed(self.size() as u64 - 1, |c| c.or(word))
    }
    fn all_gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
        self.timed(words.len() as u64 * (self.size() as u64 - 1), |c| c.all_gather(words))
    }
    fn all_gather_into(&self, words: &[u64], into: &mut Vec<u64>) {
        self.timed(words.len() as u64 * (self.size() as u64 - 1), |c| c.all_gather_into(words, into));
    }
    fn gather(&self, words: Vec<u64>) -> Vec<Vec<u64>> {
        let sent = if self.rank() == 0 { 0 } else { words.len() as u64 };
        self.timed(sent, |c| c.gather(words))
    }
    fn broadcast(&self, words: Vec<u64>) -> Vec<u64> {
        let sent = if self.rank() == 0 { words.len() as u64 * (self.size() as u64 - 1) } else { 0 };
        self.timed(sent, |c| c.broadcast(words))
    }
}
