//! The messages between the ranks of a distributed run, as words (`u64`; floats by their
//! bits, so nothing is rounded on the way). One exchange primitive carries every
//! pattern the ranks need; a communicator may serve the others with its own collectives.
//!
//! Two communicators: [`Threads`], ranks as threads of one process (what the tests of
//! the decomposition use, with no MPI installed), and, with the cargo feature `mpi`,
//! `Mpi` over an MPI world (`mpirun -np N riser run SCENE`).

use std::ops::Range;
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

    /// Halo planes in place: in each of `fields` (in order), the runs `send[r]` go to
    /// rank r, and what rank r sent fills the runs `receive[r]`, in the order both sides
    /// list them. No run goes to or comes from this rank, and the received runs overlap
    /// neither each other nor a sent one (a rank sends what it computed and receives
    /// what it did not). Packed into words here; MPI sends the runs from and into the
    /// fields themselves.
    fn swap_in_place(&self, fields: &mut [&mut [f64]], send: &[Vec<Range<usize>>], receive: &[Vec<Range<usize>>]) {
        let put = |run: &[f64], words: &mut Vec<u64>| words.extend(run.iter().map(|x| x.to_bits()));
        let take =
            |words: &[u64], run: &mut [f64]| run.iter_mut().zip(words).for_each(|(x, &w)| *x = f64::from_bits(w));
        swap_packed(self, fields, send, receive, 1, put, take, &mut Vec::new(), &mut Vec::new());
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

/// A swap of runs of `fields` ([`Comm::swap_in_place`]) as one flat message each way,
/// items of `width` words, each run written by `put` and read by `take`, through the
/// buffers `outgoing` and `incoming` kept by the caller. The incoming buffer only
/// grows (the exchange overwrites what it receives): shrinking and growing it again
/// re-zeroed up to half a megabyte at every swap.
#[allow(clippy::too_many_arguments)]
pub fn swap_packed<C: Comm + ?Sized, T>(
    comm: &C,
    fields: &mut [&mut [T]],
    send: &[Vec<Range<usize>>],
    receive: &[Vec<Range<usize>>],
    width: usize,
    put: impl Fn(&[T], &mut Vec<u64>),
    take: impl Fn(&[u64], &mut [T]),
    outgoing: &mut Vec<u64>,
    incoming: &mut Vec<u64>,
) {
    let count =
        |runs: &Vec<Range<usize>>| fields.len() * width * runs.iter().map(ExactSizeIterator::len).sum::<usize>();
    let send_counts: Vec<usize> = send.iter().map(count).collect();
    let receive_counts: Vec<usize> = receive.iter().map(count).collect();
    outgoing.clear();
    for runs in send {
        for field in fields.iter() {
            for run in runs {
                put(&field[run.clone()], outgoing);
            }
        }
    }
    let received = receive_counts.iter().sum();
    if incoming.len() < received {
        incoming.resize(received, 0);
    }
    comm.exchange_known(outgoing, &send_counts, &mut incoming[..received], &receive_counts);
    let mut at = 0;
    for runs in receive {
        for field in fields.iter_mut() {
            for run in runs {
                let words = run.len() * width;
                take(&incoming[at..at + words], &mut field[run.clone()]);
                at += words;
            }
        }
    }
}

/// The pieces of `field` a swap sends and fills ([`Comm::swap_in_place`]): each run of
/// `send` as (rank, values) and each of `receive` as (rank, values to fill), both in
/// list order (rank by rank, each rank's runs in order).
///
/// # Panics
/// If a received run overlaps another or a sent one, or lies outside the field.
pub fn carve<'a>(
    field: &'a mut [f64],
    send: &[Vec<Range<usize>>],
    receive: &[Vec<Range<usize>>],
) -> (Vec<(usize, &'a [f64])>, Vec<(usize, &'a mut [f64])>) {
    let listed = |runs: &[Vec<Range<usize>>]| -> Vec<(usize, Range<usize>)> {
        runs.iter().enumerate().flat_map(|(r, runs)| runs.iter().map(move |run| (r, run.clone()))).collect()
    };
    let mut received: Vec<(usize, usize, Range<usize>)> =
        listed(receive).into_iter().enumerate().map(|(order, (r, run))| (order, r, run)).collect();
    received.sort_by_key(|(_, _, run)| run.start);
    // The field cut at the received runs: the gaps between them are shared (what is sent
    // lies in them), the runs themselves exclusive.
    let (mut rest, mut offset) = (field, 0);
    let mut gaps: Vec<(usize, &'a [f64])> = Vec::with_capacity(received.len() + 1);
    let mut filled: Vec<(usize, usize, &'a mut [f64])> = Vec::with_capacity(received.len());
    for (order, r, run) in received {
        assert!(run.start >= offset, "carve: received run {run:?} overlaps another");
        let (gap, tail) = rest.split_at_mut(run.start - offset);
        let (piece, tail) = tail.split_at_mut(run.len());
        gaps.push((offset, gap));
        filled.push((order, r, piece));
        (rest, offset) = (tail, run.end);
    }
    gaps.push((offset, rest));
    let sent = listed(send)
        .into_iter()
        .map(|(r, run)| {
            let at = gaps.partition_point(|&(start, _)| start <= run.start) - 1;
            let (start, gap) = gaps[at];
            assert!(run.end <= start + gap.len(), "carve: sent run {run:?} overlaps a received one");
            (r, &gap[run.start - start..run.end - start])
        })
        .collect();
    filled.sort_by_key(|&(order, _, _)| order);
    (sent, filled.into_iter().map(|(_, r, piece)| (r, piece)).collect())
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
    use super::{carve, Comm};
    use mpi::collective::SystemOperation;
    use mpi::datatype::{Partition, PartitionMut};
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use mpi::Count;
    use std::ops::Range;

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

        fn swap_in_place(&self, fields: &mut [&mut [f64]], send: &[Vec<Range<usize>>], receive: &[Vec<Range<usize>>]) {
            let me = self.rank();
            assert!(send[me].is_empty() && receive[me].is_empty(), "swap_in_place: no run to or from this rank");
            let runs = |lists: &[Vec<Range<usize>>]| lists.iter().map(Vec::len).sum::<usize>();
            let requests = fields.len() * (runs(send) + runs(receive));
            let carved: Vec<_> = fields.iter_mut().map(|field| carve(field, send, receive)).collect();
            mpi::request::multiple_scope(requests, |scope, requests| {
                // One tag per field: the runs between two ranks match in the order posted.
                for (tag, (sent, filled)) in carved.into_iter().enumerate() {
                    let tag = tag as mpi::Tag;
                    for (r, piece) in filled {
                        let from = self.world.process_at_rank(r as mpi::Rank);
                        requests.add(from.immediate_receive_into_with_tag(scope, piece, tag));
                    }
                    for (r, piece) in sent {
                        requests
                            .add(self.world.process_at_rank(r as mpi::Rank).immediate_send_with_tag(scope, piece, tag));
                    }
                }
                requests.wait_all(&mut Vec::new());
            });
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

    /// A swap's pieces are the runs it names, sent and received in list order, at the
    /// field's two ends (the periodic seam's halo planes) as well as inside it.
    #[test]
    fn carve_cuts_the_runs_named() {
        let mut field: Vec<f64> = (0..20).map(f64::from).collect();
        // Rank 1 of 3 owns 4..16: it sends its first and last planes (of 2 values),
        // and receives 0..2 and 18..20 from rank 0 (listed seam-first), 16..18 from rank 2.
        let send = vec![vec![4..6, 14..16], vec![], vec![14..16, 12..14]];
        let receive = vec![vec![18..20, 0..2], vec![], vec![16..18]];
        let (sent, filled) = carve(&mut field, &send, &receive);
        let sent: Vec<(usize, Vec<f64>)> = sent.into_iter().map(|(r, s)| (r, s.to_vec())).collect();
        let expected: Vec<(usize, Vec<f64>)> =
            vec![(0, vec![4.0, 5.0]), (0, vec![14.0, 15.0]), (2, vec![14.0, 15.0]), (2, vec![12.0, 13.0])];
        assert_eq!(sent, expected);
        let ranks: Vec<usize> = filled.iter().map(|(r, _)| *r).collect();
        assert_eq!(ranks, [0, 0, 2]);
        for (n, (_, piece)) in filled.into_iter().enumerate() {
            piece.fill(-1.0 - n as f64);
        }
        assert_eq!(&field[..2], [-2.0, -2.0], "the second run from rank 0");
        assert_eq!(&field[16..], [-3.0, -3.0, -1.0, -1.0], "rank 2's run, then rank 0's first");
        assert_eq!(field[2..16], (2..16).map(f64::from).collect::<Vec<_>>()[..], "the rest untouched");
        // A swap that would fill what it sends is refused.
        let mut field = vec![0.0; 8];
        let refused = std::panic::catch_unwind(move || {
            carve(&mut field, &[vec![2..4]], &[vec![3..5]]);
        });
        assert!(refused.is_err(), "a sent run overlapping a received one");
    }

    /// [`Comm::swap_in_place`] delivers each rank's runs into the others' fields.
    #[test]
    fn threads_swap_runs_in_place() {
        let fields: Vec<_> = on_ranks(2, |c| {
            let r = c.rank();
            // Rank r owns 5r..5r+5 of a periodic line of 10, with one halo value a side.
            let mut a: Vec<f64> = (0..10).map(|i| if i / 5 == r { i as f64 } else { f64::NAN }).collect();
            let mut b: Vec<f64> = a.iter().map(|x| -x).collect();
            let (first, last) = (5 * r, 5 * r + 4);
            let mut send = vec![Vec::new(); 2];
            send[1 - r] = vec![first..first + 1, last..last + 1];
            let mut receive = vec![Vec::new(); 2];
            receive[1 - r] = vec![(last + 1) % 10..(last + 1) % 10 + 1, (first + 9) % 10..(first + 9) % 10 + 1];
            c.swap_in_place(&mut [&mut a, &mut b], &send, &receive);
            (a, b)
        })
        .into_iter()
        .map(Result::unwrap)
        .collect();
        let (a0, b0) = &fields[0];
        assert_eq!((a0[5], a0[9]), (5.0, 9.0), "rank 1's first and last values, each where it belongs");
        assert_eq!((b0[5], b0[9]), (-5.0, -9.0), "each field its own");
        assert!(a0[6..9].iter().all(|x| x.is_nan()), "nothing else received");
        let (a1, _) = &fields[1];
        assert_eq!((a1[4], a1[0]), (4.0, 0.0));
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
    fn swap_in_place(&self, fields: &mut [&mut [f64]], send: &[Vec<Range<usize>>], receive: &[Vec<Range<usize>>]) {
        let me = self.rank();
        let runs = send.iter().enumerate().filter(|(r, _)| *r != me).flat_map(|(_, runs)| runs);
        let words = fields.len() as u64 * runs.map(|run| run.len() as u64).sum::<u64>();
        self.timed(words, |c| c.swap_in_place(fields, send, receive));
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
