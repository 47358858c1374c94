#pragma once
// The model-file schema: every table and key the loader accepts, declared once. The
// loader reads only keys declared here and refuses every other key with a suggestion;
// docs/model-format.md is generated from the same declaration.
#include <string>
#include <vector>

namespace ase {

struct SchemaKey {
    std::string table;        // e.g. "structure"
    std::string key;          // e.g. "k_alpha"
    std::string type;         // "number" | "integer" | "string" | "boolean"
    std::string unit;         // SI or the unit the key name says; "-" if dimensionless
    std::string range;        // allowed values, as validated
    std::string requirement;  // "required", "optional (default ...)", "either ... or ..."
    std::string description;  // meaning and conventions
};

struct SchemaTable {
    std::string name;
    bool required = true;
    std::string description;
};

struct ModelSchema {
    std::vector<SchemaTable> tables;
    std::vector<SchemaKey> keys;

    bool has_table(const std::string& table) const;
    bool has_key(const std::string& table, const std::string& key) const;
    std::vector<std::string> keys_of(const std::string& table) const;
};

// The one model-file schema (a function-local constant).
const ModelSchema& model_schema();

// The candidate closest to `word` by optimal-string-alignment (Damerau–Levenshtein)
// distance, ignoring case, if that distance is at most 2 and below the word's length;
// empty otherwise. Used for "did you mean" hints.
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace ase
