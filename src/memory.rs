//! What a world holds on the heap, store by store: the bytes per ball and per contact of each model, counted
//! from the arrays themselves, so a layout change shows in the figures without anyone updating a table by
//! hand. Capacities, not lengths: an upper bound on what is resident, as a large array's unused tail is never
//! touched and so never mapped in.

use std::collections::HashMap;
use std::mem::size_of;

/// One store's records and the heap bytes they hold (`tests/memory.rs` checks what each scene holds).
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
    /// Records: listed ball-ball pairs of the linear model, touching or within the skin, but for bonded pairs,
    /// whose contact the bond's slot holds.
    pub linear: Store,
    /// Records: parallel bonds, intact or broken (a broken one keeps its slot), each with its pair's linear
    /// contact. Also holds the log of breaks.
    pub bonds: Store,
    /// Records: listed smooth-joint contacts.
    pub joint_contacts: Store,
    /// Records: joint planes, each with a side mark and a rest position per ball.
    pub joints: Store,
    /// Records: listed ball-wall contacts. Also holds the walls themselves and their copy for undoing a step.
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

/// The standard map's table: a power of two of buckets, 8/7 of its capacity from 8 buckets up (one more than
/// it below), each a slot and a control byte, and a group of control bytes more.
impl<K, V> Held for HashMap<K, V> {
    fn held(&self) -> usize {
        const GROUP: usize = 16;
        let capacity = self.capacity();
        let buckets = match capacity {
            0 => return 0,
            c if c < 8 => c + 1,
            c => (c * 8 / 7).next_power_of_two(),
        };
        buckets * (size_of::<(K, V)>() + 1) + GROUP
    }
}

/// A field-by-field [`Held`] for a struct: `held!([generics] Type { field, ... })`, the sum of its fields'.
macro_rules! held {
    ([$($g:tt)*] $ty:ty { $($field:ident),* $(,)? }) => {
        impl<$($g)*> $crate::memory::Held for $ty {
            fn held(&self) -> usize {
                0 $(+ $crate::memory::Held::held(&self.$field))*
            }
        }
    };
}
pub(crate) use held;

/// A list of vectors: the list's slots and every vector's own.
pub(crate) fn nested_held<T>(v: &Vec<Vec<T>>) -> usize {
    v.held() + v.iter().map(Held::held).sum::<usize>()
}
