//! Checkpoints: the whole engine state, written so that a run continued from one is
//! bit-identical to a run that never stopped.
//!
//! Layout: a 16-byte magic, the format number (u32, little endian), the length and bytes of the
//! vibrobox-core version that wrote it, then the engine state encoded with postcard (every f64
//! as its exact 8 bytes, infinities included). The payload is not self-describing, so a
//! checkpoint is read only by the very version that wrote it; anything else is refused with a
//! message, never misread. The calendar is not stored: it is rebuilt from the disks' predicted
//! events, which restores it exactly.

use crate::calendar::Calendar;
use crate::engine::Engine;
use crate::error::{Error, Result};

/// First bytes of every checkpoint.
pub const MAGIC: &[u8; 16] = b"vibrobox-ckpt\0\0\0";
/// Format of the header and payload; bumped whenever either changes.
pub const FORMAT: u32 = 1;
/// The version of vibrobox-core, which must match to read a checkpoint.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

impl<C: Calendar> Engine<C> {
    /// The whole state as checkpoint bytes.
    pub fn save_checkpoint(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(1 << 16);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT.to_le_bytes());
        out.extend_from_slice(&(ENGINE_VERSION.len() as u32).to_le_bytes());
        out.extend_from_slice(ENGINE_VERSION.as_bytes());
        postcard::to_io(self, &mut out).map_err(|e| Error::Checkpoint(format!("cannot encode the state: {e}")))?;
        Ok(out)
    }

    /// An engine continuing exactly from checkpoint bytes written by `save_checkpoint`.
    pub fn load_checkpoint(bytes: &[u8]) -> Result<Self> {
        let refuse = |why: String| Err(Error::Checkpoint(why));
        if bytes.len() < 24 || &bytes[..16] != MAGIC {
            return refuse("not a vibrobox checkpoint (wrong magic bytes)".into());
        }
        let format = u32::from_le_bytes(bytes[16..20].try_into().expect("4 bytes"));
        if format != FORMAT {
            return refuse(format!("checkpoint format {format}, this vibrobox reads format {FORMAT} only"));
        }
        let len = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes")) as usize;
        let Some(version) = bytes.get(24..24 + len).and_then(|v| std::str::from_utf8(v).ok()) else {
            return refuse("damaged header".into());
        };
        if version != ENGINE_VERSION {
            return refuse(format!(
                "written by vibrobox-core {version}, this is {ENGINE_VERSION}; continue it with the version that wrote it"
            ));
        }
        let (mut engine, rest): (Self, &[u8]) = postcard::take_from_bytes(&bytes[24 + len..])
            .map_err(|e| Error::Checkpoint(format!("damaged state: {e}")))?;
        if !rest.is_empty() {
            return refuse(format!("damaged state: {} unexpected trailing bytes", rest.len()));
        }
        engine.config().validate()?;
        engine.rebuild_calendar();
        Ok(engine)
    }
}

#[cfg(test)]
mod tests {
    use crate::{Engine, EngineConfig};

    fn refusal(bytes: &[u8]) -> String {
        match Engine::<crate::TournamentTree>::load_checkpoint(bytes) {
            Ok(_) => panic!("a bad checkpoint was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn continuing_from_a_checkpoint_is_bit_identical() {
        let mut a = Engine::new(EngineConfig::paper_bed(2.0)).unwrap();
        a.advance(0.3, 200_000).unwrap();
        let bytes = a.save_checkpoint().unwrap();
        let mut b: Engine = Engine::load_checkpoint(&bytes).unwrap();
        b.check().unwrap();
        let end = a.end_time();
        a.advance(end, u64::MAX).unwrap();
        b.advance(end, u64::MAX).unwrap();
        assert_eq!(a.disks(), b.disks());
        assert_eq!(a.counters(), b.counters());
        let (sa, sb) = (a.summary(), b.summary());
        assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
    }

    #[test]
    fn foreign_bytes_and_other_versions_are_refused() {
        let e = Engine::new(EngineConfig::paper_bed(1.0)).unwrap();
        let mut bytes = e.save_checkpoint().unwrap();
        assert!(refusal(b"hello, world, this is not it").contains("magic"));
        bytes[16] = 99;
        assert!(refusal(&bytes).contains("format 99"));
        bytes[16] = 1;
        let v = 24;
        bytes[v] = b'9';
        assert!(refusal(&bytes).contains("written by vibrobox-core 9"));
    }
}
