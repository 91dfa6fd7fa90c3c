//! Structure-of-arrays particle columns.

/// The particles, one `Vec` per quantity, all of the same length.
///
/// Storage order is the cell-sort order of the last neighbour rebuild and carries no
/// meaning; `id` is the particle's stable name (assigned 0..N at creation, never
/// changed) and is what anything that lives across steps refers to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Position [m], in [0, L] of the periodic box.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    /// Velocity [m/s].
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub vz: Vec<f64>,
    /// Net contact force of the last force evaluation [N].
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub fz: Vec<f64>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// 1 / mass [1/kg].
    pub inv_mass: Vec<f64>,
    /// Stable identity, 0..N.
    pub id: Vec<u64>,
    /// Acceleration from the gas, held over a fluid step [m/s²]; empty without gas.
    pub ax: Vec<f64>,
    pub ay: Vec<f64>,
    pub az: Vec<f64>,
    /// Angular velocity [rad/s]; empty without friction (nothing else turns a sphere).
    pub wx: Vec<f64>,
    pub wy: Vec<f64>,
    pub wz: Vec<f64>,
}

impl Particles {
    /// Empty columns with room for `n` particles.
    #[must_use]
    pub fn with_capacity(n: usize) -> Self {
        let col = || Vec::with_capacity(n);
        Self {
            x: col(),
            y: col(),
            z: col(),
            vx: col(),
            vy: col(),
            vz: col(),
            fx: col(),
            fy: col(),
            fz: col(),
            radius: col(),
            inv_mass: col(),
            id: Vec::with_capacity(n),
            ax: Vec::new(),
            ay: Vec::new(),
            az: Vec::new(),
            wx: Vec::new(),
            wy: Vec::new(),
            wz: Vec::new(),
        }
    }

    /// Whether the particles carry angular velocity.
    #[must_use]
    pub fn spins(&self) -> bool {
        !self.wx.is_empty()
    }

    /// Gives every particle an angular velocity of zero, if it has none yet.
    pub fn enable_spin(&mut self) {
        let n = self.len();
        for column in [&mut self.wx, &mut self.wy, &mut self.wz] {
            column.resize(n, 0.0);
        }
    }

    /// Number of particles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no particles.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Appends one particle at rest with zero force.
    pub fn push(&mut self, id: u64, position: [f64; 3], velocity: [f64; 3], radius: f64, mass: f64) {
        self.x.push(position[0]);
        self.y.push(position[1]);
        self.z.push(position[2]);
        self.vx.push(velocity[0]);
        self.vy.push(velocity[1]);
        self.vz.push(velocity[2]);
        self.fx.push(0.0);
        self.fy.push(0.0);
        self.fz.push(0.0);
        self.radius.push(radius);
        self.inv_mass.push(1.0 / mass);
        self.id.push(id);
        if self.spins() {
            for column in [&mut self.wx, &mut self.wy, &mut self.wz] {
                column.push(0.0);
            }
        }
    }

    /// Every f64 column, so that code which must touch all of them (permute, checks)
    /// cannot forget one.
    pub fn f64_columns_mut(&mut self) -> [&mut Vec<f64>; 11] {
        [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.vx,
            &mut self.vy,
            &mut self.vz,
            &mut self.fx,
            &mut self.fy,
            &mut self.fz,
            &mut self.radius,
            &mut self.inv_mass,
        ]
    }

    /// Heap bytes held by the columns, for memory reports. Every column is named here
    /// (a new one fails to compile until it is counted).
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        let Self { x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass, id, ax, ay, az, wx, wy, wz } = self;
        [x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass, ax, ay, az, wx, wy, wz]
            .into_iter()
            .map(crate::heap_bytes)
            .sum::<usize>()
            + crate::heap_bytes(id)
    }

    /// Reorders every column so that new slot `k` holds old slot `order[k]`.
    ///
    /// `order` must be a permutation of 0..N. `scratch` is reused between calls so a
    /// rebuild does not allocate once it has grown to N.
    pub fn permute(&mut self, order: &[u32], scratch: &mut Vec<f64>) {
        assert_eq!(order.len(), self.len(), "permutation length must equal particle count");
        scratch.resize(order.len(), 0.0);
        let n = order.len();
        let Self { x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass, id: _, ax, ay, az, wx, wy, wz } = self;
        let state = [x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass];
        let external = [ax, ay, az, wx, wy, wz].into_iter().filter(|c| c.len() == n);
        for column in state.into_iter().chain(external) {
            for (dst, &src) in scratch.iter_mut().zip(order) {
                *dst = column[src as usize];
            }
            std::mem::swap(column, scratch);
        }
        // Ids go through the same f64 scratch as raw bits (moves only, no arithmetic, so
        // every bit survives), so a rebuild allocates nothing.
        for (dst, &src) in scratch.iter_mut().zip(order) {
            *dst = f64::from_bits(self.id[src as usize]);
        }
        for (id, v) in self.id.iter_mut().zip(scratch.iter()) {
            *id = v.to_bits();
        }
    }

    /// Sets `out` to the particles at `slots`, in that order: every column, the held gas
    /// acceleration where there is one.
    pub fn gather_into(&self, slots: &[u32], out: &mut Self) {
        let Self { x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass, id, ax, ay, az, wx, wy, wz } = self;
        let state = [x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass];
        let into = [
            &mut out.x,
            &mut out.y,
            &mut out.z,
            &mut out.vx,
            &mut out.vy,
            &mut out.vz,
            &mut out.fx,
            &mut out.fy,
            &mut out.fz,
            &mut out.radius,
            &mut out.inv_mass,
        ];
        for (column, picked) in state.into_iter().zip(into) {
            pick(column, slots, picked);
        }
        pick(id, slots, &mut out.id);
        let optional = [(ax, &mut out.ax), (ay, &mut out.ay), (az, &mut out.az)];
        let spin = [(wx, &mut out.wx), (wy, &mut out.wy), (wz, &mut out.wz)];
        for (column, picked) in optional.into_iter().chain(spin) {
            if column.is_empty() {
                picked.clear();
            } else {
                pick(column, slots, picked);
            }
        }
    }

    /// Writes back what a step changes (positions, velocities, contact forces, spin) of
    /// `sub`, gathered from `slots` by [`Particles::gather_into`].
    pub fn scatter_from(&mut self, sub: &Self, slots: &[u32]) {
        let Self { x, y, z, vx, vy, vz, fx, fy, fz, wx, wy, wz, .. } = self;
        let changed = [&sub.x, &sub.y, &sub.z, &sub.vx, &sub.vy, &sub.vz, &sub.fx, &sub.fy, &sub.fz];
        let spin = [(wx, &sub.wx), (wy, &sub.wy), (wz, &sub.wz)].into_iter().filter(|(c, _)| !c.is_empty());
        for (column, values) in [x, y, z, vx, vy, vz, fx, fy, fz].into_iter().zip(changed).chain(spin) {
            for (&value, &s) in values.iter().zip(slots) {
                column[s as usize] = value;
            }
        }
    }

    /// Total momentum [kg m/s], summed in the given slot order (pass an id-ordered
    /// index for a result that does not depend on storage order).
    #[must_use]
    pub fn momentum_in_order(&self, slots: &[u32]) -> [f64; 3] {
        let mut p = [0.0; 3];
        for &k in slots {
            let k = k as usize;
            let m = 1.0 / self.inv_mass[k];
            p[0] += m * self.vx[k];
            p[1] += m * self.vy[k];
            p[2] += m * self.vz[k];
        }
        p
    }

    /// Kinetic energy per direction [J], summed in the given slot order.
    #[must_use]
    pub fn kinetic_energy_in_order(&self, slots: &[u32]) -> [f64; 3] {
        let mut e = [0.0; 3];
        for &k in slots {
            let k = k as usize;
            let half_m = 0.5 / self.inv_mass[k];
            e[0] += half_m * self.vx[k] * self.vx[k];
            e[1] += half_m * self.vy[k] * self.vy[k];
            e[2] += half_m * self.vz[k] * self.vz[k];
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::Particles;

    #[test]
    fn permute_moves_every_column_together() {
        let mut p = Particles::with_capacity(4);
        for i in 0..4u64 {
            let f = i as f64;
            p.push(i, [f, 10.0 + f, 20.0 + f], [30.0 + f, 40.0 + f, 50.0 + f], 60.0 + f, 1.0 / (70.0 + f));
        }
        // Give every column, forces and gas accelerations included, distinct values.
        for (k, column) in p.f64_columns_mut().into_iter().enumerate() {
            column.iter_mut().enumerate().for_each(|(i, v)| *v = (100 * k + i) as f64);
        }
        for (k, column) in [&mut p.ax, &mut p.ay, &mut p.az].into_iter().enumerate() {
            *column = (0..4).map(|i| (1000 * (k + 1) + i) as f64).collect();
        }
        let before = p.clone();
        let order = [2u32, 0, 3, 1];
        p.permute(&order, &mut Vec::new());
        let mut after = p.clone();
        let mut reference = before.clone();
        let pairs = after.f64_columns_mut().into_iter().zip(reference.f64_columns_mut());
        let external = [(&p.ax, &before.ax), (&p.ay, &before.ay), (&p.az, &before.az)];
        for (moved, original) in
            pairs.map(|(a, b)| (a.clone(), b.clone())).chain(external.map(|(a, b)| (a.clone(), b.clone())))
        {
            for (k, &src) in order.iter().enumerate() {
                assert_eq!(moved[k], original[src as usize]);
            }
        }
        for (k, &src) in order.iter().enumerate() {
            assert_eq!(p.id[k], before.id[src as usize]);
        }
    }
}

/// `out` = `column` at `slots`, in order.
pub(crate) fn pick<T: Copy>(column: &[T], slots: &[u32], out: &mut Vec<T>) {
    out.clear();
    out.extend(slots.iter().map(|&s| column[s as usize]));
}
