//! Why a drawn camera pair was rejected: one name per check, as counted in a pair label's
//! `rejections` and summed in the manifest's (`docs/dataset-format.md`, "Validity checks").

use serde::{Deserialize, Serialize};

/// A validity check a drawn camera pair failed. The serialised names are the keys of the
/// `rejections` maps in labels and the manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// A camera centre within `camera_margin_m` of a placed object or room surface (check 1).
    CameraInGeometry,
    /// The target's silhouette covers fewer than `min_target_pixels` in a view (check 2).
    TargetTooSmall,
    /// More than `max_occluded_percent` of the target's silhouette is hidden (check 3).
    TargetOccluded,
    /// The centre pixel of a view does not show the target (check 4).
    TargetCentreHidden,
    /// A procedural room's camera centre outside the room, or within the margin of its walls.
    CameraOutsideRoom,
    /// A calibration board corner projects outside the image (or near its edge), or onto a
    /// pixel that does not show the board.
    BoardCornerNotVisible,
}

impl Rejection {
    /// Every reason: the four checks of every dataset in order, then those of procedural rooms
    /// and calibration boards.
    pub const ALL: [Self; 6] = [
        Self::CameraInGeometry,
        Self::TargetTooSmall,
        Self::TargetOccluded,
        Self::TargetCentreHidden,
        Self::CameraOutsideRoom,
        Self::BoardCornerNotVisible,
    ];

    /// The name written in labels and the manifest (the serialised form).
    pub const fn name(self) -> &'static str {
        match self {
            Self::CameraInGeometry => "camera_in_geometry",
            Self::TargetTooSmall => "target_too_small",
            Self::TargetOccluded => "target_occluded",
            Self::TargetCentreHidden => "target_centre_hidden",
            Self::CameraOutsideRoom => "camera_outside_room",
            Self::BoardCornerNotVisible => "board_corner_not_visible",
        }
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_serialised_forms() {
        for reason in Rejection::ALL {
            let json = serde_json::to_string(&reason).unwrap();
            assert_eq!(json, format!("\"{}\"", reason.name()));
            assert_eq!(serde_json::from_str::<Rejection>(&json).unwrap(), reason);
        }
    }
}
