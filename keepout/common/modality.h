#pragma once

// The study's two conditions (thesis §4.1), shared by the simulation that runs trials and the
// analysis that reads them back.

#include <optional>
#include <string_view>

namespace keepout {

/// Without the safety area, force or visual aids; or with all three.
enum class Modality { kUnconstrained, kConstrained };

/// "unconstrained" or "constrained", as the trials CSV writes it.
constexpr const char* ModalityName(Modality modality) {
  return modality == Modality::kConstrained ? "constrained" : "unconstrained";
}

/// The modality a word names, or nullopt for any other word.
constexpr std::optional<Modality> ParseModality(std::string_view word) {
  if (word == "unconstrained") return Modality::kUnconstrained;
  if (word == "constrained") return Modality::kConstrained;
  return std::nullopt;
}

}  // namespace keepout
