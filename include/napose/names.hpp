// napose/names.hpp: the inverse of the to_string() of napose's enums (Status, Method,
// Camera::Model, Loss, FinalRefinement): the value of a name, as the Python API spells it.
//
// Each enum's header lists its values in order (kStatuses, kMethods, kCameraModels, kLosses,
// kFinalRefinements); from_string(name, kMethods) is the Method whose to_string() is name, or
// std::nullopt when none is.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

namespace napose {

template <class Enum, std::size_t N>
constexpr std::optional<Enum> from_string(std::string_view name, const Enum (&values)[N]) {
  for (Enum value : values)
    if (name == to_string(value)) return value;
  return std::nullopt;
}

}  // namespace napose
