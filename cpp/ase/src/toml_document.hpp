// The one way the engine's TOML readers (model files, the C API's simulation options)
// configure toml++ and parse a document. Private to the project's libraries: the
// installed headers do not expose toml++.
#pragma once

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
// toml++ 3.3 asserts what its parser goes on to check: parse_key asserts that a table
// header starts with a key character, so "[)odel]" or a control character there aborted
// every build without NDEBUG (found by scripts/fuzz) where a release build reports the
// parse error. Its assertions check input, not invariants: compiled out in every build.
#define TOML_ASSERT(expr) static_cast<void>(0)
#include <toml++/toml.h>

#include <sstream>
#include <string>

#include "ase/errors.hpp"
#include "ase/model.hpp"

namespace ase::detail {

// The document `text` (named `source` in messages): refused first where toml++ 3.3 has
// undefined behaviour (check_toml_text), then InvalidInput with the line of a parse error.
inline toml::table parse_toml_document(const std::string& text, const std::string& source) {
    check_toml_text(text, source);
    try {
        return toml::parse(text, source);
    } catch (const toml::parse_error& e) {
        std::ostringstream msg;
        msg << source << ":" << e.source().begin.line << ": malformed TOML: " << e.description();
        throw InvalidInput(msg.str());
    }
}

}  // namespace ase::detail
