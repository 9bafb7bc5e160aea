#pragma once

// The console's pedals as every front end reports them (plain types: no middleware).

namespace keepout {

/// The console's foot pedals, as the session uses them: the pointer pedal (the dVRK's COAG, or
/// the one the config names), the clutch, and the camera pedal.
enum class Pedal { kPointer, kClutch, kCamera };

/// What a pedal message says. The dVRK sends 1 while a pedal is held and 0 once it is released;
/// dVRK 2.x sends 2 for a press shorter than its debounce, which is both at once: a tap.
enum class PedalEvent { kReleased, kPressed, kTapped };

}  // namespace keepout
