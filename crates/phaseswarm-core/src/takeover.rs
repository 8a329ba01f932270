//! Leader takeover (robust methods only): when the leader fails, the robots that notice it
//! elect a follower to lead, decentralized, within a fixed number of message hops.
//!
//! Not in the paper: under the paper's methods (`forces`, `cbf`, `cbf-cos`, `cbf-perturb`) a
//! failed leader is never replaced. Under `cbf-rhr`, `cbf-yield` and `cbf-robust` it is, unless
//! `faults.failures.takeover = false`.
//!
//! # Information
//! Every robot knows the **mission**: the waypoint path and the target (the same data the
//! leader follows). The leader's heading message (`crate::observation::Observation::leader_heading`,
//! one message from the leader to the robots within r_v per control period) also carries its
//! path progress `s_l` (one number more); every robot keeps the last one it received.
//!
//! # The election
//! 1. **Noticing.** A stopped leader's failure beacon flags it failed in the observation of
//!    every robot within r_v (at the failure step); a vanished leader is noticed one period
//!    later, by its missing heading message, by the robots that had it within r_v. These robots
//!    are the **witnesses** (running robots only). A stopped leader that no running robot sees
//!    is noticed by the first that comes within r_v of it.
//! 2. **Candidacy.** Each witness computes its key: its distance to the leader's **next
//!    waypoint** (the first waypoint beyond `s_l` — the mission is known), ties broken by its
//!    own position (x, then y): no robot index enters, so the election does not depend on
//!    robot numbering.
//! 3. **Flooding.** For [`ELECTION_ROUNDS`] control periods, each participant (a running robot
//!    within 2 r_v of where the leader failed: the witnesses and the robots that relay for
//!    them) broadcasts the smallest key it knows to the robots within r_v — one message of three
//!    numbers per period, one hop per period — and keeps the smallest of its own and those it
//!    receives ([`round`]: a function of its own value and its neighbours' messages only).
//! 4. **Decision.** After the last round, a witness whose own key is still the smallest it knows
//!    becomes the leader: from the next step on its role is `leader`, it follows the path from
//!    `s_l` on, and it sends the leader's heading message. Every other robot sees its role
//!    beacon, as it saw the first leader's.
//!
//! With the participants' graph connected within [`ELECTION_ROUNDS`] hops, exactly one witness
//! wins. If it is not (a split swarm), more than one may: the simulation supports one leader, so
//! it takes the winner with the smallest key and counts the others
//! ([`TakeoverReport::winners`]); in every run we measured there was one.
//!
//! The new leader fails like any robot; if it does, the election runs again.
//!
//! # The new leader waits for the swarm
//! A leader that took over keeps the swarm together: every running robot relays the swarm's
//! **tail** ([`Tail`]: the smallest path progress among the robots connected to it, one hop
//! per period, one number per message), and the new leader's cruise speed is scaled by
//! `wait_pace` of its lag behind that tail (1 up to [`TAIL_LAG`], 0 from
//! `TAIL_LAG + TAIL_RAMP`). The robots behind a leader that stopped in the
//! gap then have time to pass it before the front of the swarm is out of their range.

use crate::faults::FailureFaults;
use crate::geometry::Vec2;
use crate::methods::Method;
use crate::path::Path;
use crate::validation::ValidationError;

/// Whether a failed leader is taken over in a run of `method` with `failures`: the leader can
/// fail, the method is a robust one, and `takeover` is not `false`.
pub(crate) fn enabled(method: Method, failures: &FailureFaults) -> bool {
    failures.leader && !method.is_paper_method() && failures.takeover != Some(false)
}

/// `takeover = true` under one of the paper's methods is an error: they never take over.
pub fn validate(method: Method, failures: &FailureFaults) -> Result<(), ValidationError> {
    if failures.takeover == Some(true) && method.is_paper_method() {
        return Err(ValidationError::new(
            "faults.failures.takeover",
            format!(
                "method {method} is one of the paper's, which never replace a failed leader: \
                 use cbf-rhr, cbf-yield or cbf-robust, or remove the key"
            ),
        ));
    }
    Ok(())
}

/// Message hops (control periods) of the flooding: 10 periods, 0.2 s with Table 1.
pub const ELECTION_ROUNDS: usize = 10;

/// A robot's candidacy key: its distance to the failed leader's next waypoint, then its
/// position (x, then y) to break ties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Distance to the failed leader's next waypoint (m).
    pub distance: f64,
    /// The candidate's position when it computed the key.
    pub position: Vec2,
}

impl Key {
    /// The key of a robot at `x` for next waypoint `w`.
    pub fn new(x: Vec2, w: Vec2) -> Key {
        Key {
            distance: x.distance(w),
            position: x,
        }
    }

    /// Whether `self` beats `other` (total order: distance, x, y, each by `total_cmp`).
    pub fn less(&self, other: &Key) -> bool {
        self.distance
            .total_cmp(&other.distance)
            .then(self.position.x.total_cmp(&other.position.x))
            .then(self.position.y.total_cmp(&other.position.y))
            .is_lt()
    }
}

/// One round of flooding at a robot: the smallest of its own value and the values it hears
/// from its neighbours within r_v (`None`: a robot that knows no candidate yet).
pub fn round(own: Option<Key>, heard: impl IntoIterator<Item = Option<Key>>) -> Option<Key> {
    heard.into_iter().flatten().fold(own, |best, k| match best {
        Some(b) if !k.less(&b) => Some(b),
        _ => Some(k),
    })
}

/// The failed leader's next waypoint: the first waypoint whose arc length exceeds `progress`
/// (the last waypoint when there is none).
pub(crate) fn next_waypoint(path: &Path, progress: f64) -> Vec2 {
    let mut s = 0.0;
    let pts = path.points();
    for k in 1..pts.len() {
        s += pts[k - 1].distance(pts[k]);
        if s > progress {
            return pts[k];
        }
    }
    path.end()
}

/// What a takeover did, for the run's report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TakeoverReport {
    /// When the failed leader was noticed (s).
    pub(crate) noticed_time: f64,
    /// When the new leader took its role (s).
    pub time: f64,
    /// The new leader's index.
    pub leader: usize,
    /// Witnesses that declared themselves leader (1 in a connected election).
    pub winners: usize,
    /// Elections held (more than one when a new leader failed too).
    pub(crate) elections: usize,
}

/// An election in progress, or the last one's result.
#[derive(Debug, Clone)]
pub struct Election {
    /// The failed leader's index.
    failed_leader: usize,
    /// The step the failure was noticed (the first round).
    start: usize,
    /// Where the leader failed.
    origin: Vec2,
    /// The leader's next waypoint.
    waypoint: Vec2,
    /// Each robot's own key (witnesses only).
    own: Vec<Option<Key>>,
    /// Each robot's smallest known key.
    best: Vec<Option<Key>>,
    /// Scratch: the next round's values.
    next: Vec<Option<Key>>,
    rounds: usize,
}

impl Election {
    /// Start an election over `positions` for the leader `failed_leader` that failed at
    /// `origin`, noticed at step `start`; `running(j)`: whether robot `j` is running. `None`
    /// when no running robot is within r_v of `origin` (nobody noticed).
    pub fn start(
        start: usize,
        failed_leader: usize,
        origin: Vec2,
        waypoint: Vec2,
        positions: &[Vec2],
        running: &dyn Fn(usize) -> bool,
        r_v: f64,
    ) -> Option<Election> {
        let own: Vec<Option<Key>> = positions
            .iter()
            .enumerate()
            .map(|(j, &x)| {
                (j != failed_leader && running(j) && x.distance(origin) <= r_v)
                    .then(|| Key::new(x, waypoint))
            })
            .collect();
        own.iter().any(Option::is_some).then(|| Election {
            failed_leader,
            start,
            origin,
            waypoint,
            best: own.clone(),
            next: vec![None; own.len()],
            own,
            rounds: 0,
        })
    }

    /// The step the failure was noticed.
    pub(crate) fn start_step(&self) -> usize {
        self.start
    }

    /// The failed leader.
    pub fn failed_leader(&self) -> usize {
        self.failed_leader
    }

    /// The failed leader's next waypoint, the one the keys measure to.
    pub fn waypoint(&self) -> Vec2 {
        self.waypoint
    }

    /// One round of flooding among the participants (running robots within 2 r_v of the
    /// origin): each keeps [`round`] of its value and its neighbours' within r_v. Returns the
    /// winners (witnesses whose own key is their best) after the last round, in index order;
    /// empty before.
    pub fn advance(
        &mut self,
        positions: &[Vec2],
        running: &dyn Fn(usize) -> bool,
        r_v: f64,
    ) -> Vec<usize> {
        let part: Vec<usize> = (0..positions.len())
            .filter(|&j| {
                j != self.failed_leader
                    && running(j)
                    && positions[j].distance(self.origin) <= 2.0 * r_v
            })
            .collect();
        for &i in &part {
            let heard = part
                .iter()
                .filter(|&&j| j != i && positions[j].distance(positions[i]) <= r_v)
                .map(|&j| self.best[j]);
            self.next[i] = round(self.best[i], heard);
        }
        for &i in &part {
            self.best[i] = self.next[i];
        }
        self.rounds += 1;
        if self.rounds < ELECTION_ROUNDS {
            return Vec::new();
        }
        (0..positions.len())
            .filter(|&j| running(j) && self.own[j].is_some() && self.own[j] == self.best[j])
            .collect()
    }

    /// The own key of robot `j` (witnesses only).
    pub fn key(&self, j: usize) -> Option<Key> {
        self.own[j]
    }

    /// The smallest key robot `j` knows so far.
    pub fn best(&self, j: usize) -> Option<Key> {
        self.best[j]
    }
}

/// The swarm's tail as each robot knows it: the smallest path progress (arc length of the
/// nearest mission-path point) of the robots connected to it within [`TAIL_HOPS`] hops,
/// relayed hop by hop, one hop per control period. Each message is a pair (progress, hops):
/// robot `i` keeps the smallest progress among its own `(s_i, 0)` and `(value_j, hops_j + 1)`
/// of every running `j` within r_v (the period before), dropping pairs beyond [`TAIL_HOPS`]
/// hops. Every relay adds a hop, so a value whose robot is no longer connected (echoed back and
/// forth) expires within [`TAIL_HOPS`] periods.
#[derive(Debug, Clone, Default)]
pub struct Tail {
    value: Vec<(f64, u32)>,
    next: Vec<(f64, u32)>,
    order: Vec<usize>,
}

/// Hops a tail value travels at most (a 20-robot column is about 20 hops long).
pub const TAIL_HOPS: u32 = 30;

/// The better of two tail pairs: the smaller progress, then the fewer hops.
fn better(a: (f64, u32), b: (f64, u32)) -> (f64, u32) {
    if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

impl Tail {
    /// One period of relaying.
    pub fn advance(
        &mut self,
        path: &Path,
        positions: &[Vec2],
        running: &dyn Fn(usize) -> bool,
        r_v: f64,
    ) {
        let n = positions.len();
        if self.value.len() != n {
            self.value = positions
                .iter()
                .map(|&x| (path.nearest_arc_length(x), 0))
                .collect();
            self.next = self.value.clone();
        }
        self.order.clear();
        self.order.extend((0..n).filter(|&j| running(j)));
        self.order
            .sort_by(|&a, &b| positions[a].x.total_cmp(&positions[b].x).then(a.cmp(&b)));
        for (k, &i) in self.order.iter().enumerate() {
            let x = positions[i];
            let mut t = (path.nearest_arc_length(x), 0);
            let mut hear = |j: usize| {
                let (v, h) = self.value[j];
                if h < TAIL_HOPS && positions[j].distance(x) <= r_v {
                    t = better(t, (v, h + 1));
                }
            };
            for &j in self.order[..k].iter().rev() {
                if x.x - positions[j].x > r_v {
                    break;
                }
                hear(j);
            }
            for &j in &self.order[k + 1..] {
                if positions[j].x - x.x > r_v {
                    break;
                }
                hear(j);
            }
            self.next[i] = t;
        }
        for &i in &self.order {
            self.value[i] = self.next[i];
        }
    }

    /// Robot `i`'s tail value.
    pub fn get(&self, i: usize) -> f64 {
        self.value.get(i).map_or(f64::NAN, |v| v.0)
    }
}

/// The new leader's pace: 1 while the swarm's tail lags it by at most [`TAIL_LAG`] m along
/// the path, falling linearly to 0 at `TAIL_LAG + TAIL_RAMP` m (NaN lag: 1).
pub(crate) fn wait_pace(lag: f64) -> f64 {
    if lag.is_nan() {
        return 1.0;
    }
    ((TAIL_LAG + TAIL_RAMP - lag) / TAIL_RAMP).clamp(0.0, 1.0)
}

/// Lag of the swarm's tail (m) up to which a new leader keeps its pace. Tuned on seeds 0–49
/// (leader stopped at 30 s, gaps 2.5 and 3.0 m) over (lag, ramp) in {1, 1.5, 2, 2.5, 3, 4, 6} ×
/// {1, 2, 2.5, 3} m: a short lag keeps the swarm together but so slow that it arrives after the
/// run's end; a long one does not wait, and the rear is left behind the stopped leader. Not
/// scaled with the swarm: a swarm longer than `TAIL_LAG + TAIL_RAMP` along the path (the
/// 56-robot slalom course) keeps a new leader at pace 0 (docs/faults.md, measured).
pub const TAIL_LAG: f64 = 2.5;
/// Beyond [`TAIL_LAG`], the lag over which its pace falls to 0 (m).
pub(crate) const TAIL_RAMP: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn round_keeps_the_smallest_key() {
        let w = v(10.0, 0.0);
        let a = Key::new(v(9.0, 0.0), w);
        let b = Key::new(v(5.0, 0.0), w);
        assert_eq!(round(Some(b), [None, Some(a)]), Some(a));
        assert_eq!(round(Some(a), [Some(b)]), Some(a));
        assert_eq!(round(None, [None]), None);
        // Ties in distance: by x, then y.
        let c = Key::new(v(10.0, 1.0), w);
        let d = Key::new(v(10.0, -1.0), w);
        assert_eq!(round(Some(c), [Some(d)]), Some(d));
        assert_eq!(round(Some(d), [Some(c)]), Some(d));
    }

    #[test]
    fn next_waypoint_is_beyond_the_progress() {
        let p = Path::new(&[v(0.0, 0.0), v(2.0, 0.0), v(5.0, 0.0)]);
        assert_eq!(next_waypoint(&p, 0.0), v(2.0, 0.0));
        assert_eq!(next_waypoint(&p, 1.99), v(2.0, 0.0));
        assert_eq!(next_waypoint(&p, 2.0), v(5.0, 0.0));
        assert_eq!(next_waypoint(&p, 9.0), v(5.0, 0.0));
    }

    /// A chain of robots: the key of the far end travels one hop per round, so it wins only
    /// when the rounds cover the chain; every witness agrees on one winner.
    #[test]
    fn the_nearest_witness_wins_after_the_rounds() {
        let r_v = 1.5;
        // Leader (index 0) failed at the origin; witnesses within 1.5 m, relays up to 3 m.
        let xs = vec![
            v(0.0, 0.0),
            v(-0.5, 0.5),
            v(1.2, 0.0),
            v(0.5, 1.0),
            v(2.5, 0.0),
            v(9.0, 9.0),
        ];
        let run = |_: usize| true;
        let w = v(5.0, 0.0);
        let mut e = Election::start(3, 0, xs[0], w, &xs, &run, r_v).unwrap();
        // Robot 4 is beyond r_v of the origin: a relay, not a candidate; robot 5 takes no part.
        assert!(e.key(4).is_none() && e.key(5).is_none() && e.key(2).is_some());
        for _ in 1..ELECTION_ROUNDS {
            assert!(e.advance(&xs, &run, r_v).is_empty());
        }
        assert_eq!(e.advance(&xs, &run, r_v), vec![2]);
        // Nobody within r_v: no election.
        assert!(Election::start(0, 0, v(50.0, 50.0), w, &xs, &run, r_v).is_none());
        // Failed robots are no candidates.
        let not2 = |j: usize| j != 2;
        let mut e = Election::start(3, 0, xs[0], w, &xs, &not2, r_v).unwrap();
        let mut won = Vec::new();
        for _ in 0..ELECTION_ROUNDS {
            won = e.advance(&xs, &not2, r_v);
        }
        assert_eq!(won, vec![3]);
    }

    /// The tail travels one hop per period along a chain, and a robot cut off from the chain
    /// drops out of it; the new leader's pace follows its lag.
    #[test]
    fn the_tail_is_relayed_hop_by_hop() {
        let p = Path::new(&[v(0.0, 0.0), v(20.0, 0.0)]);
        let mut xs = vec![
            v(10.0, 0.0),
            v(9.0, 0.0),
            v(8.0, 0.0),
            v(7.0, 0.0),
            v(2.0, 0.0),
        ];
        let run = |_: usize| true;
        let mut t = Tail::default();
        t.advance(&p, &xs, &run, 1.5);
        // Robot 4 is out of everyone's range: robot 0 knows robot 1's progress only.
        assert_eq!((t.get(0), t.get(3), t.get(4)), (9.0, 7.0, 2.0));
        t.advance(&p, &xs, &run, 1.5);
        assert_eq!(t.get(0), 8.0);
        t.advance(&p, &xs, &run, 1.5);
        assert_eq!(t.get(0), 7.0);
        // Robot 3 moves out of range: its progress, echoed among the others, expires within
        // `TAIL_HOPS` periods (and not much sooner).
        xs[3] = v(30.0, 30.0);
        for _ in 0..TAIL_HOPS - 5 {
            t.advance(&p, &xs, &run, 1.5);
        }
        assert_eq!(t.get(0), 7.0);
        for _ in 0..10 {
            t.advance(&p, &xs, &run, 1.5);
        }
        assert_eq!(t.get(0), 8.0);
        // A failed robot neither relays nor counts.
        let not1 = |j: usize| j != 1;
        for _ in 0..TAIL_HOPS + 2 {
            t.advance(&p, &xs, &not1, 1.5);
        }
        assert_eq!(t.get(0), 10.0);
        assert_eq!(wait_pace(0.0), 1.0);
        assert_eq!(wait_pace(TAIL_LAG), 1.0);
        assert_eq!(wait_pace(TAIL_LAG + 0.5 * TAIL_RAMP), 0.5);
        assert_eq!(wait_pace(TAIL_LAG + TAIL_RAMP + 1.0), 0.0);
        assert_eq!(wait_pace(f64::NAN), 1.0);
    }

    /// Two witnesses that cannot hear each other (no relay between them) both win: the case
    /// the report's `winners` counts.
    #[test]
    fn a_disconnected_election_has_two_winners() {
        let xs = vec![v(0.0, 0.0), v(-1.4, 0.0), v(1.4, 0.0)];
        let run = |_: usize| true;
        let mut e = Election::start(0, 0, xs[0], v(5.0, 0.0), &xs, &run, 1.5).unwrap();
        let mut won = Vec::new();
        for _ in 0..ELECTION_ROUNDS {
            won = e.advance(&xs, &run, 1.5);
        }
        assert_eq!(won, vec![1, 2]);
    }
}
