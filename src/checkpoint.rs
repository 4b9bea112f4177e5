//! Checkpoint files: a world written to disk with everything its next step reads (balls, walls, every contact
//! list with its history, bonds with their drawn strengths, joints with their side marks, the break log, time,
//! step and the generators' states), so that loading it and cycling on gives the same bits as never having
//! stopped. The format is ours: little-endian fields in a fixed order behind a header that names the format
//! version and the dimension, and a checksum over the rest, so that a file from another version, of the other
//! dimension, truncated or damaged is refused before anything is built from it.
//!
//! Each state type lists its fields once with [`persist!`] beside its definition; a field added to the type
//! and not to the list is a compile error there (the loader builds the value with every field named).

use std::path::Path;

use crate::error::{Error, Result};

/// A value saved as a checkpoint file of its own, told apart from the other kinds by its first eight bytes.
pub trait Checkpoint: Persist {
    const MAGIC: &'static [u8; 8];
    /// What the value is, for messages ("world", "specimen").
    const WHAT: &'static str;
}

/// The first eight bytes of each kind of checkpoint, to name a file of the wrong kind.
const KINDS: [(&[u8; 8], &str); 2] = [(b"RDMWORLD", "world"), (b"RDMSPECI", "specimen")];
/// Raised whenever the layout of any persisted type changes, or what it holds (5: an empty contact list keeps
/// no per-ball offsets; 6: a bond keeps its radius, not its section, and not its last normal; 7: a bond's slot
/// holds its pair's linear contact and a status, intact, broken or idle); a file of another version is
/// refused.
pub const FORMAT_VERSION: u32 = 7;
/// Magic, version, dimension, payload length, checksum.
const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 8;

/// A value written to and read back from a checkpoint.
pub trait Persist: Sized {
    fn put(&self, out: &mut Vec<u8>);
    fn take(r: &mut Reader) -> Result<Self>;
}

/// The unread rest of a checkpoint's payload.
pub struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn bytes<const N: usize>(&mut self) -> Result<[u8; N]> {
        if self.bytes.len() < N {
            return Err(damaged("it ends in the middle of a value"));
        }
        let (head, rest) = self.bytes.split_at(N);
        self.bytes = rest;
        Ok(head.try_into().expect("split at N"))
    }

    /// A length, refused where it promises more items than bytes remain (each item takes at least one).
    fn length(&mut self) -> Result<usize> {
        let n = u64::take(self)?;
        if n > self.bytes.len() as u64 {
            return Err(damaged(&format!(
                "a list of {n} items in {} bytes",
                self.bytes.len()
            )));
        }
        Ok(n as usize)
    }
}

fn damaged(what: &str) -> Error {
    Error::invalid("checkpoint", format!("the file is damaged: {what}"))
}

macro_rules! persist_number {
    ($($t:ty),*) => {$(
        impl Persist for $t {
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn take(r: &mut Reader) -> Result<Self> {
                Ok(<$t>::from_le_bytes(r.bytes()?))
            }
        }
    )*};
}

persist_number!(f64, u64, u32, i8);

impl Persist for usize {
    fn put(&self, out: &mut Vec<u8>) {
        (*self as u64).put(out);
    }
    fn take(r: &mut Reader) -> Result<Self> {
        usize::try_from(u64::take(r)?).map_err(|_| damaged("an index beyond this machine's range"))
    }
}

impl Persist for bool {
    fn put(&self, out: &mut Vec<u8>) {
        out.push(u8::from(*self));
    }
    fn take(r: &mut Reader) -> Result<Self> {
        match r.bytes::<1>()?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(damaged(&format!("{b} where a flag is 0 or 1"))),
        }
    }
}

impl<T: Persist> Persist for Vec<T> {
    fn put(&self, out: &mut Vec<u8>) {
        self.len().put(out);
        for x in self {
            x.put(out);
        }
    }
    fn take(r: &mut Reader) -> Result<Self> {
        let n = r.length()?;
        (0..n).map(|_| T::take(r)).collect()
    }
}

impl<T: Persist> Persist for Option<T> {
    fn put(&self, out: &mut Vec<u8>) {
        self.is_some().put(out);
        if let Some(x) = self {
            x.put(out);
        }
    }
    fn take(r: &mut Reader) -> Result<Self> {
        Ok(if bool::take(r)? {
            Some(T::take(r)?)
        } else {
            None
        })
    }
}

impl<A: Persist, B: Persist> Persist for (A, B) {
    fn put(&self, out: &mut Vec<u8>) {
        self.0.put(out);
        self.1.put(out);
    }
    fn take(r: &mut Reader) -> Result<Self> {
        Ok((A::take(r)?, B::take(r)?))
    }
}

impl<const N: usize> Persist for [f64; N] {
    fn put(&self, out: &mut Vec<u8>) {
        for x in self {
            x.put(out);
        }
    }
    fn take(r: &mut Reader) -> Result<Self> {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = f64::take(r)?;
        }
        Ok(a)
    }
}

impl Persist for [u64; 4] {
    fn put(&self, out: &mut Vec<u8>) {
        for x in self {
            x.put(out);
        }
    }
    fn take(r: &mut Reader) -> Result<Self> {
        Ok([u64::take(r)?, u64::take(r)?, u64::take(r)?, u64::take(r)?])
    }
}

/// A field-by-field [`Persist`] for a struct: `persist!([generics] Type { field, ... })`, invoked where the
/// struct is defined so private fields are in reach.
macro_rules! persist {
    ([$($g:tt)*] $ty:ty { $($field:ident),* $(,)? }) => {
        impl<$($g)*> $crate::checkpoint::Persist for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                $($crate::checkpoint::Persist::put(&self.$field, out);)*
            }
            fn take(r: &mut $crate::checkpoint::Reader) -> $crate::error::Result<Self> {
                Ok(Self { $($field: $crate::checkpoint::Persist::take(r)?,)* })
            }
        }
    };
}

/// A [`Persist`] for a field-less enum by its discriminant: `persist_tag!(Type { Variant = 0, ... })`.
macro_rules! persist_tag {
    ($ty:ty { $($variant:ident = $tag:literal),* $(,)? }) => {
        impl $crate::checkpoint::Persist for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                let tag: u32 = match self { $(Self::$variant => $tag,)* };
                $crate::checkpoint::Persist::put(&tag, out);
            }
            fn take(r: &mut $crate::checkpoint::Reader) -> $crate::error::Result<Self> {
                match <u32 as $crate::checkpoint::Persist>::take(r)? {
                    $($tag => Ok(Self::$variant),)*
                    t => Err($crate::checkpoint::unknown_tag(stringify!($ty), t)),
                }
            }
        }
    };
}

pub(crate) use {persist, persist_tag};

pub(crate) fn unknown_tag(what: &str, tag: u32) -> Error {
    damaged(&format!("{tag} is no {what}"))
}

/// FNV-1a: not cryptographic, but any truncation or flipped byte changes it, and it stays the same across
/// Rust versions and machines. The checksum of a checkpoint's payload; the calibration's journal keys and the
/// bench's state digest use it too.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `value` as a checkpoint of a `dim`-dimensional scene.
pub(crate) fn encode<T: Checkpoint>(value: &T, dim: usize) -> Vec<u8> {
    let mut payload = vec![];
    value.put(&mut payload);
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(T::MAGIC);
    FORMAT_VERSION.put(&mut out);
    (dim as u32).put(&mut out);
    payload.len().put(&mut out);
    fnv1a(&payload).put(&mut out);
    out.extend_from_slice(&payload);
    out
}

/// The dimension a checkpoint of a `T` names in its header, or why the bytes are no such checkpoint this
/// version reads.
pub(crate) fn dimension<T: Checkpoint>(bytes: &[u8]) -> Result<usize> {
    let mark = bytes.get(..8).filter(|_| bytes.len() >= HEADER_LEN);
    if mark != Some(T::MAGIC.as_slice()) {
        let other = KINDS
            .iter()
            .find(|(magic, _)| mark == Some(magic.as_slice()));
        return Err(Error::invalid(
            "checkpoint",
            match other {
                Some((_, what)) => format!("a {what} checkpoint, loaded as a {}", T::WHAT),
                None => {
                    "not a rockdem checkpoint (its first bytes are not the checkpoint mark)".into()
                }
            },
        ));
    }
    let mut r = Reader {
        bytes: &bytes[8..HEADER_LEN],
    };
    let version = u32::take(&mut r)?;
    if version != FORMAT_VERSION {
        return Err(Error::invalid(
            "checkpoint",
            format!(
                "written in checkpoint format {version}; this rockdem reads format {FORMAT_VERSION}"
            ),
        ));
    }
    Ok(u32::take(&mut r)? as usize)
}

/// The value a checkpoint holds, checked against its header: format, dimension, length and checksum.
pub(crate) fn decode<T: Checkpoint>(bytes: &[u8], dim: usize) -> Result<T> {
    let found = dimension::<T>(bytes)?;
    if found != dim {
        return Err(Error::invalid(
            "checkpoint",
            format!("a {found}D scene, loaded as a {dim}D one"),
        ));
    }
    let mut r = Reader {
        bytes: &bytes[16..HEADER_LEN],
    };
    let (length, sum) = (u64::take(&mut r)?, u64::take(&mut r)?);
    let payload = &bytes[HEADER_LEN..];
    if payload.len() as u64 != length {
        return Err(damaged(&format!(
            "{} bytes of state where the header promises {length} (truncated?)",
            payload.len()
        )));
    }
    if fnv1a(payload) != sum {
        return Err(damaged("its checksum does not match its contents"));
    }
    let mut r = Reader { bytes: payload };
    let value = T::take(&mut r)?;
    if !r.bytes.is_empty() {
        return Err(damaged(&format!(
            "{} bytes left over after the state",
            r.bytes.len()
        )));
    }
    Ok(value)
}

/// Writes `value`, a `dim`-dimensional scene's, to `path`.
pub(crate) fn save<T: Checkpoint>(value: &T, dim: usize, path: &Path) -> Result<()> {
    write_file(path, &encode(value, dim))
}

/// Reads the `dim`-dimensional `T` [`save`] wrote to `path`.
pub(crate) fn load<T: Checkpoint>(path: &Path, dim: usize) -> Result<T> {
    decode(&read_file(path)?, dim)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    // Written beside the target and renamed over it, so a crash mid-write leaves the old checkpoint whole.
    let partial = path.with_extension("partial");
    std::fs::write(&partial, bytes)
        .and_then(|()| std::fs::rename(&partial, path))
        .map_err(|e| Error::invalid("path", format!("cannot write {}: {e}", path.display())))
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path)
        .map_err(|e| Error::invalid("path", format!("cannot read {}: {e}", path.display())))
}
