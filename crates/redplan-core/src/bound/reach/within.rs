//! Live sets and what a pass may keep of them: the sets of earlier passes, of a coarser grid and
//! of tests at lower speeds, met cell by cell.

use super::grid::Grid;
use crate::bound::polygon::{self, Piece};

/// A live set: sorted cell codes and their pieces.
pub type Live = [(u64, Piece)];

/// Sorts pieces by cell and merges those of one cell (the octagon holding them all); the result
/// does not depend on the order they came in, so not on the thread count.
pub(super) fn merge_pieces(pieces: &mut Vec<(u64, Piece)>) {
    pieces.sort_unstable_by_key(|p| p.0);
    pieces.dedup_by(|later, kept| {
        if later.0 == kept.0 {
            kept.1 = polygon::merge(&kept.1, &later.1);
            true
        } else {
            false
        }
    });
}

/// What a pass may keep: at stage boundary k, only the states of `sets[k]` (every state when
/// `None`, or when `sets` is shorter). Each set holds every state at s_k of every motion that
/// keeps the limits over the whole path, so the live set may be cut to it soundly.
#[derive(Debug, Clone, Default)]
pub struct Within {
    pub(super) sets: Vec<Option<Vec<(u64, Piece)>>>,
}

impl Within {
    pub(super) fn at(&self, k: usize) -> Option<&[(u64, Piece)]> {
        self.sets.get(k).and_then(|s| s.as_deref())
    }

    /// The states both allow, boundary by boundary (sets of one grid): each holds every state of
    /// every motion that keeps the limits, so their meet does too.
    pub fn meet(self, other: &Within) -> Within {
        let n = self.sets.len().max(other.sets.len());
        let mut mine = self.sets;
        mine.resize(n, None);
        let sets = mine
            .into_iter()
            .enumerate()
            .map(|(k, set)| match (set, other.at(k)) {
                (Some(a), Some(b)) => Some(intersect(a, b)),
                (Some(a), None) => Some(a),
                (None, b) => b.map(<[_]>::to_vec),
            })
            .collect();
        Within { sets }
    }

    /// The sets of a coarser grid's passes seen on `fine`, a grid of twice the cells along each
    /// side over the same eta' range: each cell of a set becomes its four children, each with
    /// the part of the parent's octagon inside it (in the child's units), at every boundary of
    /// `fine` that is a boundary of `coarse` (the others are left free).
    pub fn refined(&self, coarse: &Grid, fine: &Grid) -> Within {
        debug_assert!(fine.nx == 2 * coarse.nx && fine.ny == 2 * coarse.ny && fine.ymax == coarse.ymax);
        let sets = fine
            .knots
            .iter()
            .map(|s| {
                let k = coarse.knots.binary_search_by(|x| x.total_cmp(s)).ok()?;
                Some(refine_set(coarse, fine, self.at(k)?))
            })
            .collect();
        Within { sets }
    }
}

/// The states of `live` that are also in `keep`: cell by cell, the meet of the two octagons
/// (both sorted by code; a cell whose meet is empty is dropped).
pub(super) fn intersect(live: Vec<(u64, Piece)>, keep: &[(u64, Piece)]) -> Vec<(u64, Piece)> {
    let mut out = Vec::with_capacity(live.len().min(keep.len()));
    let mut rest = keep;
    for (code, piece) in live {
        let at = rest.partition_point(|x| x.0 < code);
        rest = &rest[at..];
        if let Some(&(c, ref other)) = rest.first()
            && c == code
        {
            let met = polygon::meet(&piece, other);
            if !polygon::is_empty(&met) {
                out.push((code, met));
            }
        }
    }
    out
}

/// A set of `coarse` seen on `fine` (twice the cells along each side): each cell becomes its
/// four children, each with the part of the parent's piece inside it.
pub(super) fn refine_set(coarse: &Grid, fine: &Grid, set: &Live) -> Vec<(u64, Piece)> {
    let mut out = Vec::with_capacity(4 * set.len());
    for (code, piece) in set {
        let (i, j) = coarse.cell_of(*code);
        for (a, b) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let child = polygon::child(piece, a, b);
            if !polygon::is_empty(&child) {
                out.push((fine.code(2 * i + a, 2 * j + b), child));
            }
        }
    }
    out.sort_unstable_by_key(|p| p.0);
    out
}
