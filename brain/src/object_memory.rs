//! Object permanence for ES: a free object that drops out of view for a few ticks is
//! still there.
//!
//! A missed detection (see `sensation::NoiseModel`) makes an object vanish from one
//! tick's view. Table I compares each perception with the previous one, so without a
//! memory every miss would read as "object missing" and raise the re-learning flag. The
//! memory keeps each free object's last seen position and puts it back into the view
//! while it has been unseen for at most `hold_ticks`; an object seen carried or deposited
//! is forgotten at once. With no noise nothing is ever missed, and the view is unchanged.

use std::collections::BTreeMap;

use crate::sensation::{SeenObject, View};

#[derive(Debug, Clone, Default)]
pub struct ObjectMemory {
    hold_ticks: u64,
    /// Object id → (last seen position, tick it was last seen).
    seen: BTreeMap<usize, ([f64; 2], u64)>,
}

impl ObjectMemory {
    pub fn new(hold_ticks: u64) -> Self {
        Self {
            hold_ticks,
            seen: BTreeMap::new(),
        }
    }

    /// The view with recently missed free objects restored at their last seen position.
    pub fn recall(&mut self, mut view: View) -> View {
        for id in &view.taken {
            self.seen.remove(id);
        }
        for object in &view.objects {
            self.seen.insert(object.id, (object.position, view.tick));
        }
        let hold = self.hold_ticks;
        self.seen
            .retain(|_, (_, tick)| view.tick.saturating_sub(*tick) <= hold);
        for (&id, &(position, _)) in &self.seen {
            if !view.objects.iter().any(|o| o.id == id) {
                view.objects.push(SeenObject { id, position });
            }
        }
        view.objects.sort_by_key(|o| o.id);
        view
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(tick: u64, objects: &[usize], taken: &[usize]) -> View {
        View {
            tick,
            objects: objects
                .iter()
                .map(|&id| SeenObject {
                    id,
                    position: [id as f64, 0.0],
                })
                .collect(),
            taken: taken.to_vec(),
            robots: Vec::new(),
            info: Default::default(),
        }
    }

    fn ids(view: &View) -> Vec<usize> {
        view.objects.iter().map(|o| o.id).collect()
    }

    #[test]
    fn a_missed_object_is_held_for_a_while_then_dropped() {
        let mut memory = ObjectMemory::new(2);
        assert_eq!(ids(&memory.recall(view(0, &[0, 1], &[]))), vec![0, 1]);
        assert_eq!(ids(&memory.recall(view(1, &[1], &[]))), vec![0, 1]);
        assert_eq!(ids(&memory.recall(view(2, &[1], &[]))), vec![0, 1]);
        assert_eq!(ids(&memory.recall(view(3, &[1], &[]))), vec![1]);
    }

    #[test]
    fn a_taken_object_is_forgotten_at_once_and_a_full_view_is_unchanged() {
        let mut memory = ObjectMemory::new(10);
        memory.recall(view(0, &[0, 1], &[]));
        assert_eq!(ids(&memory.recall(view(1, &[1], &[0]))), vec![1]);
        let full = view(2, &[1, 2], &[0]);
        assert_eq!(memory.recall(full.clone()), full);
    }
}
