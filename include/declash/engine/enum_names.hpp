// Names of enum values for options, presets and reports: one table per enum, looked up both ways.
#pragma once

#include <cstddef>
#include <string>
#include <utility>

namespace declash {

template <class E, size_t N>
using EnumNames = std::pair<E, const char*>[N];

// The name of `value` in `names` ("?" if it has none).
template <class E, size_t N>
const char* enum_name(const EnumNames<E, N>& names, E value) {
    for (const auto& [v, name] : names)
        if (v == value) return name;
    return "?";
}

// The value named `text`; false (out unchanged) if no value has that name.
template <class E, size_t N>
bool parse_enum_name(const EnumNames<E, N>& names, const std::string& text, E& out) {
    for (const auto& [v, name] : names)
        if (text == name) {
            out = v;
            return true;
        }
    return false;
}

} // namespace declash
