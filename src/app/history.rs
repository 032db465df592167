//! Undo/redo of the parameter set (the top bar's buttons, Ctrl+Z / Ctrl+Shift+Z).

use crate::model::Params;

/// Undo/redo over whole parameter sets. An edit is committed when the pointer is released, so
/// one drag is one step while the views still update on every frame of it.
pub struct History {
    undo: Vec<Params>,
    redo: Vec<Params>,
    committed: Params,
}

const MAX_HISTORY: usize = 200;

impl History {
    pub fn new(p: Params) -> Self {
        History { undo: Vec::new(), redo: Vec::new(), committed: p }
    }

    pub fn end_frame(&mut self, current: Params, pointer_down: bool) {
        if !pointer_down && current != self.committed {
            self.undo.push(self.committed);
            if self.undo.len() > MAX_HISTORY {
                self.undo.remove(0);
            }
            self.redo.clear();
            self.committed = current;
        }
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The set to go back to (an uncommitted edit in progress is undone first).
    pub fn undo(&mut self, current: Params) -> Option<Params> {
        if current != self.committed {
            self.redo.push(current);
            return Some(self.committed);
        }
        let prev = self.undo.pop()?;
        self.redo.push(current);
        self.committed = prev;
        Some(prev)
    }

    pub fn redo(&mut self, current: Params) -> Option<Params> {
        let next = self.redo.pop()?;
        self.undo.push(current);
        self.committed = next;
        Some(next)
    }
}
