#pragma once
/// \file
/// Checked access to one TOML table of a deck. Every read marks its key as known; finish()
/// rejects keys nobody read. Every error names the file, line and dotted key and says what
/// was expected (InputError).

#include "core/types.hpp"

#include <toml.hpp>

#include <optional>
#include <set>
#include <string>
#include <vector>

namespace stalkdem::deck
{

class DeckTable
{
  public:
    /// \param path dotted key of this table, e.g. "materials[1]" (for messages)
    DeckTable(const toml::value& table, std::string path);

    bool has(const std::string& key) const;

    double number(const std::string& key) const;
    double number(const std::string& key, double fallback) const;
    std::int64_t integer(const std::string& key) const;
    std::int64_t integer(const std::string& key, std::int64_t fallback) const;
    bool boolean(const std::string& key, bool fallback) const;
    std::string string(const std::string& key) const;
    std::string string(const std::string& key, const std::string& fallback) const;
    std::vector<std::string> strings(const std::string& key) const;
    /// A choice among `allowed` (case-sensitive).
    std::string choice(const std::string& key, const std::vector<std::string>& allowed,
                       const std::string& fallback) const;

    /// A length in metres: a number (m) or a string "<number> <unit>" with unit m, cm, mm or um.
    double length(const std::string& key) const;
    double length(const std::string& key, double fallback) const;
    Vec3 vec3(const std::string& key) const;
    Vec3 vec3(const std::string& key, const Vec3& fallback) const;
    /// A 3-vector of lengths; each element a number (m) or a string with a unit.
    Vec3 lengthVec3(const std::string& key) const;
    Vec3 lengthVec3(const std::string& key, const Vec3& fallback) const;
    std::vector<std::int64_t> integers(const std::string& key) const;
    /// An array of numbers (integers are accepted).
    std::vector<double> numbers(const std::string& key) const;
    /// An array of lengths in metres; each element a number (m) or a string with a unit.
    std::vector<double> lengths(const std::string& key) const;
    /// One length or an array of them (as `lengths`); `fallback` when the key is absent.
    std::vector<double> lengthOrLengths(const std::string& key, double fallback) const;
    /// A table of numbers: an array of rows of exactly `width` numbers each (at least one row).
    std::vector<std::vector<double>> rows(const std::string& key, std::size_t width) const;

    DeckTable table(const std::string& key) const;
    std::vector<DeckTable> tables(const std::string& key) const; ///< array of tables

    /// Throws for any key that was not read.
    void finish() const;

    /// Error at `key` (or at the table when the key is absent).
    [[noreturn]] void fail(const std::string& key, const std::string& what) const;
    /// Checks lo < x < hi style constraints with a uniform message.
    double checked(const std::string& key, double value, bool ok,
                   const std::string& expected) const;

    const std::string& path() const { return _path; }

    /// "file:line" of `key` (of the table when the key is absent), for later messages.
    std::string location(const std::string& key) const;

  private:
    const toml::value& at(const std::string& key) const;
    double lengthOf(const toml::value& v, const std::string& key) const;
    std::string where(const toml::value& v) const;

    const toml::value* _table;
    std::string _path;
    mutable std::set<std::string> _used;
};

/// Parses TOML text; a syntax error becomes an InputError "name:line: TOML syntax error".
toml::value parseToml(const std::string& text, const std::string& name);

/// Parses "<number> <unit>" into metres; nullopt when the text is not a length.
std::optional<double> parseLength(const std::string& text);

} // namespace stalkdem::deck
