//! A small cache of the last few values by key: what the renderer keeps for frames that come
//! back (the viewer's preview and still frames, a bench's configurations), oldest out first.

use std::collections::VecDeque;

/// At most `capacity` entries; a miss past that drops the oldest. Lookups are linear: the
/// caches here hold 2 to 8 entries, and their keys (boxes, TFs, scenes) hash poorly.
#[derive(Debug)]
pub struct BoundedCache<K, V> {
    capacity: usize,
    entries: VecDeque<(K, V)>,
}

impl<K: PartialEq, V> BoundedCache<K, V> {
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "a cache holds at least one entry");
        BoundedCache {
            capacity,
            entries: VecDeque::with_capacity(capacity),
        }
    }

    pub fn get(&self, key: &K) -> Option<&V> {
        self.entries.iter().find(|e| e.0 == *key).map(|e| &e.1)
    }

    /// The value for `key`, made by `make` on a miss (which may evict the oldest entry).
    pub fn get_or_insert_with(&mut self, key: K, make: impl FnOnce() -> V) -> &mut V {
        let k = match self.entries.iter().position(|e| e.0 == key) {
            Some(k) => k,
            None => {
                if self.entries.len() >= self.capacity {
                    self.entries.pop_front();
                }
                self.entries.push_back((key, make()));
                self.entries.len() - 1
            }
        };
        &mut self.entries[k].1
    }

    /// [`Self::get_or_insert_with`] for a `make` that can fail (nothing is kept then).
    pub fn get_or_try_insert_with<E>(
        &mut self,
        key: K,
        make: impl FnOnce() -> Result<V, E>,
    ) -> Result<&mut V, E> {
        if let Some(k) = self.entries.iter().position(|e| e.0 == key) {
            return Ok(&mut self.entries[k].1);
        }
        let v = make()?;
        Ok(self.get_or_insert_with(key, || v))
    }

    pub fn insert(&mut self, key: K, value: V) {
        self.entries.retain(|e| e.0 != key);
        if self.entries.len() >= self.capacity {
            self.entries.pop_front();
        }
        self.entries.push_back((key, value));
    }

    pub fn clear(&mut self) {
        self.entries.clear();
    }

    pub fn values(&self) -> impl Iterator<Item = &V> {
        self.entries.iter().map(|e| &e.1)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
