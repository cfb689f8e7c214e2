//! `--shard K/N`: which pair indices one process of an N-way split renders.
//!
//! K is 0-based (0 ≤ K < N) so it can be passed straight from `$SLURM_ARRAY_TASK_ID` (with
//! `--array=0-(N-1)`) or a Kubernetes Indexed Job's `$JOB_COMPLETION_INDEX`. Shard K owns the
//! indices i with i mod N = K, which keeps every shard's mix of targets balanced.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One part of an N-way split of a dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard's number, 0-based.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl Shard {
    /// The whole dataset in one process.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether pair `index` belongs to this shard.
    pub fn owns(&self, index: u64) -> bool {
        index % u64::from(self.count) == u64::from(self.index)
    }

    /// This shard's pair indices among `0..pairs`, ascending.
    pub fn indices(&self, pairs: u64) -> impl Iterator<Item = u64> + '_ {
        (u64::from(self.index)..pairs).step_by(self.count as usize)
    }

    /// Whether this is the whole dataset.
    pub fn is_whole(&self) -> bool {
        self.count == 1
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("shard must be K/N with 0 <= K < N (K is 0-based), got `{s}`");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = k.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_indices() {
        let shards: Vec<Shard> = (0..3).map(|k| format!("{k}/3").parse().unwrap()).collect();
        let mut all: Vec<u64> = shards.iter().flat_map(|s| s.indices(10)).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(shards[1].indices(10).collect::<Vec<_>>(), vec![1, 4, 7]);
        assert!(shards[2].owns(5) && !shards[2].owns(6));
        assert!("3/3".parse::<Shard>().is_err());
        assert!("1/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!("0/1".parse::<Shard>().unwrap(), Shard::WHOLE);
    }
}
