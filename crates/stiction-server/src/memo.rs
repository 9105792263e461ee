//! Memory of finished work, bounded in bytes. A design depends only on its request and a run
//! only on the scenario's drive, friction, test and that one structure, and both are
//! deterministic: a slider that moves one structure's `te` redoes that structure alone, one that
//! moves the friction redoes the runs but not the designs. A remembered answer is the answer the
//! work would give (same bytes).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// A least-recently-used map of at most `max_bytes` (by each entry's declared cost).
pub struct Memo<V> {
    inner: Mutex<State<V>>,
    max_bytes: usize,
}

struct State<V> {
    map: HashMap<String, (Arc<V>, usize, u64)>,
    bytes: usize,
    tick: u64,
    hits: u64,
    misses: u64,
}

impl<V> Memo<V> {
    /// An empty memory of at most `max_bytes`.
    pub fn new(max_bytes: usize) -> Self {
        Memo {
            inner: Mutex::new(State {
                map: HashMap::new(),
                bytes: 0,
                tick: 0,
                hits: 0,
                misses: 0,
            }),
            max_bytes,
        }
    }

    /// The remembered value of `key`, if any.
    pub fn get(&self, key: &str) -> Option<Arc<V>> {
        let mut s = self.inner.lock().ok()?;
        s.tick += 1;
        let tick = s.tick;
        let found = s.map.get_mut(key).map(|e| {
            e.2 = tick;
            e.0.clone()
        });
        if found.is_some() {
            s.hits += 1;
        } else {
            s.misses += 1;
        }
        found
    }

    /// Whether `key` is remembered (neither a use nor a hit or miss).
    pub fn contains(&self, key: &str) -> bool {
        self.inner.lock().is_ok_and(|s| s.map.contains_key(key))
    }

    /// Remembers `value` under `key` at `cost` bytes (the key's length added), forgetting the
    /// least recently used entries to stay within the bound. A value larger than the bound is
    /// not kept.
    pub fn put(&self, key: String, value: Arc<V>, cost: usize) {
        let cost = cost + key.len() + 64;
        if cost > self.max_bytes {
            return;
        }
        let Ok(mut s) = self.inner.lock() else {
            return;
        };
        s.tick += 1;
        let tick = s.tick;
        if let Some((_, old, _)) = s.map.insert(key, (value, cost, tick)) {
            s.bytes -= old;
        }
        s.bytes += cost;
        while s.bytes > self.max_bytes {
            let Some(oldest) = s
                .map
                .iter()
                .min_by_key(|(_, e)| e.2)
                .map(|(k, _)| k.clone())
            else {
                break;
            };
            if let Some((_, c, _)) = s.map.remove(&oldest) {
                s.bytes -= c;
            }
        }
    }

    /// `(entries, bytes, hits, misses)`.
    pub fn stats(&self) -> (usize, usize, u64, u64) {
        self.inner
            .lock()
            .map_or((0, 0, 0, 0), |s| (s.map.len(), s.bytes, s.hits, s.misses))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stays_within_its_bytes_and_forgets_the_least_recent() {
        let m: Memo<u32> = Memo::new(1000);
        for i in 0..100 {
            m.put(format!("k{i}"), Arc::new(i), 100);
            assert!(m.stats().1 <= 1000);
        }
        assert!(m.get("k99").is_some());
        assert!(m.get("k0").is_none());
        m.put("a".into(), Arc::new(1), 10);
        m.put("b".into(), Arc::new(2), 10);
        assert_eq!(m.get("a").as_deref(), Some(&1));
        m.put("huge".into(), Arc::new(3), 10_000);
        assert!(m.get("huge").is_none());
    }
}
