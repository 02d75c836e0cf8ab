//! The integrator's lanes: the states of several runs of one system side by side, a quantity
//! of `W` runs in one `[f64; W]`, so that a step's algebra runs across them.

// The lane loops `for q in 0..W` index several arrays by the same lane.
#![allow(clippy::needless_range_loop)]

use super::*;

/// Lanes in a group of a batch of many runs: the width of the loops its step is made of. Four
/// `f64` are one AVX register or two SSE2 ones (the baseline of x86-64). A single run is a
/// batch of groups of one ([`Lanes`] with `W = 1`): the same code, compiled for one lane, so
/// that it does not pay for lanes it does not use.
pub const GROUP: usize = 4;

/// One quantity of a group's `W` lanes.
pub type Lane<const W: usize> = [f64; W];

/// Why a step could not be taken, and in which lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepFailure {
    /// The low-rank correction's system was singular.
    Singular { lane: usize },
    /// A lane's trial state or its refreshed measure was not finite.
    NonFinite { lane: usize },
}

/// The trial end-of-step states of a group, shown to the refresh function.
#[derive(Debug)]
pub struct GroupTrial<'a, const W: usize> {
    /// Displacements and velocities, one [`Lane`] per DOF.
    pub u: &'a [Lane<W>],
    pub v: &'a [Lane<W>],
    /// Whether each lane is still iterating: a refresh updates its own per-lane state (the
    /// vehicle's trial contact forces) only for these.
    pub pending: [bool; W],
}

/// A quantity with `rows` values per lane (a DOF, a contact, …) for up to a capacity of
/// lanes, held in groups of `W`: row `r` of lane `l` is element `l % W` of
/// entry `(l / W)·rows + r`, so that a group's rows are contiguous.
#[derive(Debug, Clone)]
pub struct LaneArray<const W: usize> {
    rows: usize,
    data: Vec<Lane<W>>,
}

impl<const W: usize> LaneArray<W> {
    /// Zeros for `capacity` lanes.
    pub fn new(rows: usize, capacity: usize) -> Self {
        Self {
            rows,
            data: vec![[0.0; W]; rows * capacity.div_ceil(W).max(1)],
        }
    }

    /// Row `row` of lane `slot`.
    #[inline]
    pub fn get(&self, slot: usize, row: usize) -> f64 {
        self.data[(slot / W) * self.rows + row][slot % W]
    }

    /// Sets row `row` of lane `slot`.
    #[inline]
    pub fn set(&mut self, slot: usize, row: usize, value: f64) {
        self.data[(slot / W) * self.rows + row][slot % W] = value;
    }

    /// Every row of group `group`.
    #[inline]
    pub fn group(&self, group: usize) -> &[Lane<W>] {
        &self.data[group * self.rows..(group + 1) * self.rows]
    }

    /// Every row of group `group`, to write.
    #[inline]
    pub fn group_mut(&mut self, group: usize) -> &mut [Lane<W>] {
        &mut self.data[group * self.rows..(group + 1) * self.rows]
    }

    /// Moves lane `from` into slot `to` and leaves zeros behind.
    pub fn move_lane(&mut self, from: usize, to: usize) {
        for row in 0..self.rows {
            let x = self.get(from, row);
            self.set(to, row, x);
            self.set(from, row, 0.0);
        }
    }
}

/// The states of up to a capacity of runs of one system, advanced together by
/// [`WilsonTheta::step`], in groups of `W` lanes ([`LaneArray`]). Lanes occupy slots
/// `0..len`; [`Lanes::swap_remove`] ends one by moving the last into its slot. The slots of
/// the last group beyond `len` hold zeros, which a step carries along harmlessly.
#[derive(Debug, Clone)]
pub struct Lanes<const W: usize> {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) capacity: usize,
    pub(super) len: usize,
    pub(super) u: LaneArray<W>,
    pub(super) v: LaneArray<W>,
    pub(super) a: LaneArray<W>,
    /// The variable damping coefficients.
    pub(super) coeffs: LaneArray<W>,
    /// The loads at both ends of the step, written by the caller.
    pub(super) load_t: LaneArray<W>,
    pub(super) load_t1: LaneArray<W>,
    /// Per group and lane: accept a first solve that leaves the variable damping's force
    /// unmoved.
    pub(super) accept_unmoved: Vec<[bool; W]>,
    /// Per lane: how its last step's iteration ended.
    pub(super) iterations: Vec<Iterations>,
    pub(super) work: Work<W>,
}

/// A step's work space for one group, shared by the groups in turn.
#[derive(Debug, Clone)]
pub(super) struct Work<const W: usize> {
    pub(super) tm: Vec<Lane<W>>,
    pub(super) tc: Vec<Lane<W>>,
    pub(super) fhat: Vec<Lane<W>>,
    pub(super) y0: Vec<Lane<W>>,
    pub(super) y: Vec<Lane<W>>,
    pub(super) tu: Vec<Lane<W>>,
    pub(super) tv: Vec<Lane<W>>,
    pub(super) ta: Vec<Lane<W>>,
    /// The accepted trials.
    pub(super) su: Vec<Lane<W>>,
    pub(super) sv: Vec<Lane<W>>,
    pub(super) sa: Vec<Lane<W>>,
    pub(super) g: Vec<Lane<W>>,
    pub(super) new_coeffs: Vec<Lane<W>>,
    pub(super) system: Vec<Lane<W>>,
}

/// A group's view of the [`Work`] space, as slices of their exact lengths: their bounds live
/// in registers, and the step's loops index them without checks.
pub(super) struct GroupWork<'a, const W: usize> {
    pub(super) tc: &'a [Lane<W>],
    pub(super) y0: &'a [Lane<W>],
    pub(super) y: &'a mut [Lane<W>],
    /// The trial state at `t + Δt`.
    pub(super) tu: &'a mut [Lane<W>],
    pub(super) tv: &'a mut [Lane<W>],
    pub(super) ta: &'a mut [Lane<W>],
    /// The accepted trials.
    pub(super) su: &'a mut [Lane<W>],
    pub(super) sv: &'a mut [Lane<W>],
    pub(super) sa: &'a mut [Lane<W>],
    pub(super) g: &'a mut [Lane<W>],
    pub(super) new_coeffs: &'a mut [Lane<W>],
    pub(super) system: &'a mut [Lane<W>],
}

impl<const W: usize> Work<W> {
    /// The slices a step of `n` DOFs, `m` of them with variable damping, works on.
    #[inline(always)]
    pub(super) fn slices(&mut self, n: usize, m: usize) -> GroupWork<'_, W> {
        GroupWork {
            tc: &self.tc[..n],
            y0: &self.y0[..n],
            y: &mut self.y[..n],
            tu: &mut self.tu[..n],
            tv: &mut self.tv[..n],
            ta: &mut self.ta[..n],
            su: &mut self.su[..n],
            sv: &mut self.sv[..n],
            sa: &mut self.sa[..n],
            g: &mut self.g[..m],
            new_coeffs: &mut self.new_coeffs[..m],
            system: &mut self.system,
        }
    }
}

impl<const W: usize> Lanes<W> {
    /// Room for `capacity` lanes of `integrator`'s system, none in use.
    pub fn new(integrator: &WilsonTheta, capacity: usize) -> Self {
        let (n, m) = (integrator.n, integrator.variable_dofs.len());
        let capacity = capacity.max(1);
        let groups = capacity.div_ceil(W);
        let rows = |r: usize| vec![[0.0; W]; r];
        let unconverged = Iterations {
            count: 0,
            converged: false,
            change: f64::NAN,
        };
        Self {
            n,
            m,
            capacity,
            len: 0,
            u: LaneArray::new(n, capacity),
            v: LaneArray::new(n, capacity),
            a: LaneArray::new(n, capacity),
            coeffs: LaneArray::new(m, capacity),
            load_t: LaneArray::new(n, capacity),
            load_t1: LaneArray::new(n, capacity),
            accept_unmoved: vec![[false; W]; groups],
            iterations: vec![unconverged; groups * W],
            work: Work {
                tm: rows(n),
                tc: rows(n),
                fhat: rows(n),
                y0: rows(n),
                y: rows(n),
                tu: rows(n),
                tv: rows(n),
                ta: rows(n),
                su: rows(n),
                sv: rows(n),
                sa: rows(n),
                g: rows(m),
                new_coeffs: rows(m),
                system: rows(m * (m + 1)),
            },
        }
    }

    /// Lanes in use.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no lane is in use.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds a lane with this state and these variable damping coefficients; returns its slot.
    ///
    /// # Panics
    /// When the batch is full, or the state or coefficients are of another size.
    pub fn push(&mut self, state: &State, coeffs: &[f64]) -> usize {
        assert!(self.len < self.capacity, "a batch of {} lanes is full", self.capacity);
        assert_eq!((state.u.len(), coeffs.len()), (self.n, self.m));
        let l = self.len;
        for i in 0..self.n {
            self.u.set(l, i, state.u[i]);
            self.v.set(l, i, state.v[i]);
            self.a.set(l, i, state.a[i]);
        }
        for (j, c) in coeffs.iter().enumerate() {
            self.coeffs.set(l, j, *c);
        }
        self.len += 1;
        l
    }

    /// Ends the lane in `slot`: the last lane moves into it (its slot becomes `slot`).
    pub fn swap_remove(&mut self, slot: usize) {
        assert!(slot < self.len);
        let last = self.len - 1;
        for array in [
            &mut self.u,
            &mut self.v,
            &mut self.a,
            &mut self.coeffs,
            &mut self.load_t,
            &mut self.load_t1,
        ] {
            if slot != last {
                array.move_lane(last, slot);
            } else {
                for row in 0..array.rows {
                    array.set(last, row, 0.0);
                }
            }
        }
        self.accept_unmoved[slot / W][slot % W] = self.accept_unmoved[last / W][last % W];
        self.iterations[slot] = self.iterations[last];
        self.len = last;
    }

    /// DOF `i`'s displacement in the lane in `slot`.
    #[inline]
    pub fn u(&self, slot: usize, i: usize) -> f64 {
        self.u.get(slot, i)
    }

    /// The variable damping coefficients of the lane in `slot`.
    pub fn coeffs(&self, slot: usize) -> Vec<f64> {
        (0..self.m).map(|j| self.coeffs.get(slot, j)).collect()
    }

    /// The state of the lane in `slot`.
    pub fn state(&self, slot: usize) -> State {
        State {
            u: (0..self.n).map(|i| self.u.get(slot, i)).collect(),
            v: (0..self.n).map(|i| self.v.get(slot, i)).collect(),
            a: (0..self.n).map(|i| self.a.get(slot, i)).collect(),
        }
    }

    /// The loads at both ends of the coming step of the group holding the lane in `slot`, one
    /// [`Lane`] per DOF, and the lane's place in them: the lane's loads are element `q` of each.
    #[inline]
    pub fn loads_mut(&mut self, slot: usize) -> (&mut [Lane<W>], &mut [Lane<W>], usize) {
        let (group, q) = (slot / W, slot % W);
        (self.load_t.group_mut(group), self.load_t1.group_mut(group), q)
    }

    /// Whether the lane in `slot` may accept a first solve that leaves the variable damping's
    /// force unmoved ([`WilsonTheta::step`]).
    #[inline]
    pub fn set_accept_unmoved(&mut self, slot: usize, accept: bool) {
        self.accept_unmoved[slot / W][slot % W] = accept;
    }

    /// How the last step's iteration of the lane in `slot` ended.
    #[inline]
    pub fn iterations(&self, slot: usize) -> Iterations {
        self.iterations[slot]
    }
}

/// How one step's iteration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iterations {
    /// Solves made.
    pub count: usize,
    /// Whether the last change was within the tolerance.
    pub converged: bool,
    /// The last change measure (N for the vehicle's contact forces).
    pub change: f64,
}
