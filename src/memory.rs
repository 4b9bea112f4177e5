//! What a world holds on the heap, store by store: the bytes per ball and per contact of each model, counted
//! from the arrays themselves (their capacities, since that is what stays resident), so a layout change shows
//! in the figures without anyone updating a table by hand.

use std::collections::HashMap;
use std::mem::size_of;

/// One store's records and the heap bytes they hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Store {
    pub records: usize,
    pub bytes: usize,
}

impl Store {
    /// Bytes per record; 0 for an empty store.
    pub fn per_record(&self) -> f64 {
        if self.records == 0 {
            0.0
        } else {
            self.bytes as f64 / self.records as f64
        }
    }
}

/// The heap a world holds, by what it serves. A contact list's store includes its adjacency, whose ball
/// offsets are a per-ball cost of a list that has any contacts; an empty list holds nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Memory {
    /// Records: balls. Their state, the step's copy of it, the stiffness sums, the neighbour-list reference
    /// positions and density scaling's factors.
    pub balls: Store,
    /// Records: listed ball-ball pairs of the linear model, touching or within the skin.
    pub linear: Store,
    /// Records: parallel bonds, intact or broken (a broken one keeps its slot).
    pub bonds: Store,
    /// Records: listed smooth-joint contacts.
    pub joint_contacts: Store,
    /// Records: joint planes, each with a side mark and a rest position per ball.
    pub joints: Store,
    /// Records: listed ball-wall contacts.
    pub walls: Store,
}

impl Memory {
    pub fn stores(&self) -> [(&'static str, Store); 6] {
        [
            ("balls", self.balls),
            ("linear", self.linear),
            ("bonds", self.bonds),
            ("joint_contacts", self.joint_contacts),
            ("joints", self.joints),
            ("walls", self.walls),
        ]
    }

    pub fn bytes(&self) -> usize {
        self.stores().iter().map(|(_, s)| s.bytes).sum()
    }
}

/// Heap bytes a container holds.
pub(crate) trait Held {
    fn held(&self) -> usize;
}

impl<T> Held for Vec<T> {
    fn held(&self) -> usize {
        self.capacity() * size_of::<T>()
    }
}

/// The slots of the table plus one control byte each, as the standard map lays them out.
impl<K, V> Held for HashMap<K, V> {
    fn held(&self) -> usize {
        self.capacity() * (size_of::<(K, V)>() + 1)
    }
}

/// A list of vectors: the list's slots and every vector's own.
pub(crate) fn nested_held<T>(v: &Vec<Vec<T>>) -> usize {
    v.held() + v.iter().map(Held::held).sum::<usize>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{Vec3, D3};
    use crate::{
        BallSpec, BondParams, Joint, JointParams, LinearParams, Settings, Strength, World,
    };

    const R: f64 = 0.01;

    /// A 6 x 6 x 6 cube of touching balls on linear contacts, stepped once so its lists are built.
    fn cube() -> World<D3> {
        let settings = Settings::<D3> {
            linear: LinearParams::new(1e8, 1.5, 0.5),
            ..Default::default()
        };
        let mut w = World::new(settings).unwrap();
        for c in 0..216 {
            let x = Vec3([c % 6, c / 6 % 6, c / 36].map(|i| (2 * i + 1) as f64 * R));
            w.add_ball(BallSpec::new(x, R, 2650.0)).unwrap();
        }
        w.cycle(1).unwrap();
        w
    }

    /// Issue 8: a linear-only scene stores no bond or joint fields, and a linear contact takes at most half
    /// of the 320 bytes it took before (the pair, the adjacency entry, the shear force and the second ball's
    /// share, the last two double-buffered); a scene pays for bonds and joints only once it has them.
    #[test]
    fn a_scene_holds_the_bytes_of_the_models_it_uses_only() {
        let mut w = cube();
        let m = w.memory();
        let none = Store::default();
        assert_eq!(
            (m.bonds, m.joint_contacts, m.joints),
            (none, none, none),
            "{m:?}"
        );
        let n = m.balls.records;
        // The adjacency's two offsets per ball are the list's per-ball share.
        let per_pair = (m.linear.bytes - 2 * 4 * (n + 1)) as f64 / m.linear.records as f64;
        println!(
            "{} listed pairs, {per_pair} bytes each; {n} balls, {} bytes each",
            m.linear.records,
            m.balls.per_record()
        );
        assert!(m.linear.records >= 540, "{m:?}");
        assert!(per_pair <= 160.0, "{per_pair} bytes per linear contact");

        let joint = JointParams::new(1e9, 31e3, 4e8, 0.5);
        w.add_joint(
            Joint::new(
                Vec3([0.0, 0.0, 6.0 * R]),
                Vec3([0.0, 0.0, 1.0]),
                None,
                joint,
            )
            .unwrap(),
        )
        .unwrap();
        let strong = Strength::exact(1e9);
        let bonds = BondParams {
            modulus: 1e8,
            stiffness_ratio: 1.5,
            radius_multiplier: 1.0,
            tensile: strong,
            cohesion: strong,
            friction_angle: 0.5,
        };
        w.set_bond_params(bonds, 7).unwrap();
        w.install_bonds(0.01 * R).unwrap();
        w.cycle(1).unwrap();
        let m = w.memory();
        println!("{m:?}");
        // The 540 touching pairs but the 36 across the joint are bonded; those 36 are the joint's.
        assert_eq!((m.bonds.records, m.joints.records), (504, 1), "{m:?}");
        assert!(m.joint_contacts.records >= 36, "{m:?}");
        assert!(m.bonds.bytes > 0 && m.joint_contacts.bytes > 0, "{m:?}");
        // A joint keeps a side mark and a rest position for every ball.
        assert!(m.joints.bytes >= n * (1 + 24), "{m:?}");
    }
}
