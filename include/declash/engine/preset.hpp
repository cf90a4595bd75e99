// Presets: every solver parameter as a JSON file, shared by the CLI (--preset, --save-preset)
// and the viewer. Unknown keys and out-of-range values are errors, never silently ignored.
#pragma once

#include <string>

#include "declash/engine/settings.hpp"

namespace declash {

// JSON text of the settings (pretty-printed, with "format" and "version" keys).
std::string preset_to_json(const SolverSettings& settings);

// Settings from JSON text; keys that are absent keep the values of `base`.
// Throws std::runtime_error naming the offending key.
SolverSettings preset_from_json(const std::string& text, const SolverSettings& base = {});

SolverSettings load_preset(const std::string& path, const SolverSettings& base = {});

} // namespace declash
