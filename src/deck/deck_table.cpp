#include "deck/deck_table.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <sstream>

namespace stalkdem::deck
{

namespace
{

std::string typeName(const toml::value& v)
{
    switch (v.type())
    {
    case toml::value_t::boolean:
        return "a boolean";
    case toml::value_t::integer:
        return "an integer";
    case toml::value_t::floating:
        return "a number";
    case toml::value_t::string:
        return "a string";
    case toml::value_t::array:
        return "an array";
    case toml::value_t::table:
        return "a table";
    default:
        return "a date/time";
    }
}

} // namespace

std::optional<double> parseLength(const std::string& text)
{
    std::size_t pos = 0;
    double value = 0;
    try
    {
        value = std::stod(text, &pos);
    }
    catch (const std::exception&)
    {
        return std::nullopt;
    }
    // std::stod also reads "nan" and "inf": no length, and a NaN position would pass every
    // later "> 0" check that is not written as !(x <= 0).
    if (!std::isfinite(value))
        return std::nullopt;
    std::string unit = text.substr(pos);
    unit.erase(0, unit.find_first_not_of(' '));
    unit.erase(unit.find_last_not_of(' ') + 1);
    if (unit == "m")
        return value;
    // Divided, not multiplied by 1e-3: "140 mm" then gives the double nearest 0.140 exactly.
    if (unit == "cm")
        return value / 1e2;
    if (unit == "mm")
        return value / 1e3;
    if (unit == "um" || unit == "\u00b5m")
        return value / 1e6;
    return std::nullopt;
}

DeckTable::DeckTable(const toml::value& table, std::string path)
    : _table(&table), _path(std::move(path))
{
    if (!table.is_table())
        fail("", "expected a table, got " + typeName(table));
}

std::string DeckTable::where(const toml::value& v) const
{
    const auto loc = v.location();
    return fmt::format("{}:{}", loc.file_name(), loc.line());
}

std::string DeckTable::location(const std::string& key) const
{
    return where(has(key) ? _table->as_table().at(key) : *_table);
}

void DeckTable::fail(const std::string& key, const std::string& what) const
{
    const std::string full = key.empty() ? _path : (_path.empty() ? key : _path + "." + key);
    const toml::value& v = (!key.empty() && has(key)) ? _table->as_table().at(key) : *_table;
    throw InputError(fmt::format("{}: key '{}': {}\n{}", where(v), full, what,
                                 toml::format_error("", v, "here", {}, false)));
}

double DeckTable::checked(const std::string& key, double value, bool ok,
                          const std::string& expected) const
{
    if (!ok || !std::isfinite(value))
        fail(key, fmt::format("expected {}, got {}", expected, value));
    return value;
}

bool DeckTable::has(const std::string& key) const
{
    return _table->as_table().count(key) != 0;
}

const toml::value& DeckTable::at(const std::string& key) const
{
    _used.insert(key);
    if (!has(key))
        fail(key, "required key is missing");
    return _table->as_table().at(key);
}

double DeckTable::number(const std::string& key) const
{
    const toml::value& v = at(key);
    if (v.is_floating())
        return v.as_floating();
    if (v.is_integer())
        return static_cast<double>(v.as_integer());
    fail(key, "expected a number, got " + typeName(v));
}

double DeckTable::number(const std::string& key, double fallback) const
{
    _used.insert(key);
    return has(key) ? number(key) : fallback;
}

std::int64_t DeckTable::integer(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_integer())
        fail(key, "expected an integer, got " + typeName(v));
    return v.as_integer();
}

std::int64_t DeckTable::integer(const std::string& key, std::int64_t fallback) const
{
    _used.insert(key);
    return has(key) ? integer(key) : fallback;
}

bool DeckTable::boolean(const std::string& key, bool fallback) const
{
    _used.insert(key);
    if (!has(key))
        return fallback;
    const toml::value& v = at(key);
    if (!v.is_boolean())
        fail(key, "expected true or false, got " + typeName(v));
    return v.as_boolean();
}

std::string DeckTable::string(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_string())
        fail(key, "expected a string, got " + typeName(v));
    return v.as_string().str;
}

std::string DeckTable::string(const std::string& key, const std::string& fallback) const
{
    _used.insert(key);
    return has(key) ? string(key) : fallback;
}

std::vector<std::string> DeckTable::strings(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array())
        fail(key, "expected an array of strings, got " + typeName(v));
    std::vector<std::string> out;
    for (const auto& e : v.as_array())
    {
        if (!e.is_string())
            fail(key, "expected an array of strings, found " + typeName(e));
        out.push_back(e.as_string().str);
    }
    return out;
}

std::string DeckTable::choice(const std::string& key, const std::vector<std::string>& allowed,
                              const std::string& fallback) const
{
    std::string s = string(key, fallback);
    for (const auto& a : allowed)
        if (a == s)
            return s;
    fail(key, fmt::format("expected one of \"{}\", got \"{}\"", fmt::join(allowed, "\", \""), s));
}

double DeckTable::lengthOf(const toml::value& v, const std::string& key) const
{
    if (v.is_floating())
        return v.as_floating();
    if (v.is_integer())
        return static_cast<double>(v.as_integer());
    if (v.is_string())
        if (auto len = parseLength(v.as_string().str))
            return *len;
    fail(key, "expected a length: a number in metres or a string such as \"4 mm\", got " +
                  (v.is_string() ? "\"" + v.as_string().str + "\"" : typeName(v)));
}

double DeckTable::length(const std::string& key) const
{
    return lengthOf(at(key), key);
}

double DeckTable::length(const std::string& key, double fallback) const
{
    _used.insert(key);
    return has(key) ? length(key) : fallback;
}

Vec3 DeckTable::vec3(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array() || v.as_array().size() != 3)
        fail(key, "expected an array of 3 numbers");
    Vec3 out;
    for (int d = 0; d < 3; ++d)
    {
        const auto& e = v.as_array()[d];
        if (e.is_floating())
            out[d] = e.as_floating();
        else if (e.is_integer())
            out[d] = static_cast<double>(e.as_integer());
        else
            fail(key, "expected an array of 3 numbers, found " + typeName(e));
    }
    return out;
}

Vec3 DeckTable::vec3(const std::string& key, const Vec3& fallback) const
{
    _used.insert(key);
    return has(key) ? vec3(key) : fallback;
}

Vec3 DeckTable::lengthVec3(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array() || v.as_array().size() != 3)
        fail(key, "expected an array of 3 lengths");
    Vec3 out;
    for (int d = 0; d < 3; ++d)
        out[d] = lengthOf(v.as_array()[d], key);
    return out;
}

Vec3 DeckTable::lengthVec3(const std::string& key, const Vec3& fallback) const
{
    _used.insert(key);
    return has(key) ? lengthVec3(key) : fallback;
}

std::vector<std::int64_t> DeckTable::integers(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array())
        fail(key, "expected an array of integers, got " + typeName(v));
    std::vector<std::int64_t> out;
    for (const auto& e : v.as_array())
    {
        if (!e.is_integer())
            fail(key, "expected an array of integers, found " + typeName(e));
        out.push_back(e.as_integer());
    }
    return out;
}

std::vector<double> DeckTable::numbers(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array())
        fail(key, "expected an array of numbers, got " + typeName(v));
    std::vector<double> out;
    for (const auto& e : v.as_array())
    {
        if (e.is_integer())
            out.push_back(static_cast<double>(e.as_integer()));
        else if (e.is_floating())
            out.push_back(e.as_floating());
        else
            fail(key, "expected an array of numbers, found " + typeName(e));
    }
    return out;
}

std::vector<double> DeckTable::lengths(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_array())
        fail(key, "expected an array of lengths (numbers in m or strings like \"4 mm\"), got " +
                      typeName(v));
    std::vector<double> out;
    for (const auto& e : v.as_array())
        out.push_back(lengthOf(e, key));
    return out;
}

std::vector<double> DeckTable::lengthOrLengths(const std::string& key, double fallback) const
{
    _used.insert(key);
    if (!has(key))
        return {fallback};
    if (at(key).is_array())
        return lengths(key);
    return {length(key)};
}

toml::value parseToml(const std::string& text, const std::string& name)
{
    try
    {
        std::istringstream in(text);
        return toml::parse(in, name);
    }
    catch (const toml::syntax_error& e)
    {
        throw InputError(
            fmt::format("{}:{}: TOML syntax error:\n{}", name, e.location().line(), e.what()));
    }
}

std::vector<std::vector<double>> DeckTable::rows(const std::string& key, std::size_t width) const
{
    const toml::value& v = at(key);
    const std::string expected = fmt::format("expected an array of rows of {} numbers", width);
    if (!v.is_array() || v.as_array().empty())
        fail(key, expected + ", got " + typeName(v));
    std::vector<std::vector<double>> out;
    for (const auto& row : v.as_array())
    {
        if (!row.is_array() || row.as_array().size() != width)
            fail(key, fmt::format("{}; row {} is not", expected, out.size() + 1));
        std::vector<double> r;
        for (const auto& e : row.as_array())
        {
            if (e.is_floating())
                r.push_back(e.as_floating());
            else if (e.is_integer())
                r.push_back(static_cast<double>(e.as_integer()));
            else
                fail(key,
                     fmt::format("{}; row {} holds {}", expected, out.size() + 1, typeName(e)));
            if (!std::isfinite(r.back()))
                fail(key,
                     fmt::format("{}; row {} holds a non-finite number", expected, out.size() + 1));
        }
        out.push_back(std::move(r));
    }
    return out;
}

DeckTable DeckTable::table(const std::string& key) const
{
    const toml::value& v = at(key);
    if (!v.is_table())
        fail(key, "expected a table, got " + typeName(v));
    return DeckTable(v, _path.empty() ? key : _path + "." + key);
}

std::vector<DeckTable> DeckTable::tables(const std::string& key) const
{
    _used.insert(key);
    std::vector<DeckTable> out;
    if (!has(key))
        return out;
    const toml::value& v = at(key);
    if (!v.is_array())
        fail(key, "expected an array of tables ([[" + key + "]]), got " + typeName(v));
    std::size_t i = 0;
    for (const auto& e : v.as_array())
    {
        const std::string p = fmt::format("{}[{}]", key, i++);
        if (!e.is_table())
            fail(key, "expected an array of tables ([[" + key + "]])");
        out.emplace_back(e, _path.empty() ? p : _path + "." + p);
    }
    return out;
}

void DeckTable::finish() const
{
    std::vector<std::string> known(_used.begin(), _used.end());
    for (const auto& [k, v] : _table->as_table())
        if (!_used.count(k))
        {
            (void)v;
            fail(k, fmt::format("unknown key; this table accepts: {}", fmt::join(known, ", ")));
        }
}

} // namespace stalkdem::deck
