/// \file
/// readStl: CGAL parses the STL; this file decides the format first, checks what CGAL does not
/// (file size against the binary header, non-finite and degenerate triangles) and turns every
/// failure into an InputError that names the file, the problem and what was expected.

#include "mesh_io/stl_io.hpp"

#include <CGAL/IO/STL.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace stalkdem::mesh
{
namespace
{

namespace fs = std::filesystem;

constexpr std::size_t kBinaryHeaderBytes = 84; ///< 80-byte comment + uint32 triangle count
constexpr std::size_t kBinaryFacetBytes = 50;  ///< normal, 3 corners (12 floats), uint16 attribute
/// Relative area below which a triangle counts as degenerate: a fraction of the squared
/// bounding-box diagonal, so the test does not depend on the file unit.
constexpr double kDegenerateAreaFraction = 1e-12;

constexpr std::string_view kExpectedStl = "expected an ASCII STL ('solid' ... 'endsolid') or a "
                                          "binary STL (84-byte header + 50 bytes per triangle)";

/// Corner type handed to CGAL. CGAL merges corners through a std::map keyed on the point; with
/// CGAL's own points a NaN compares equal to every number, so a NaN corner could merge into a
/// finite one and vanish before the finiteness check. This order puts NaN after all numbers.
struct FilePoint
{
    std::array<double, 3> x{};

    double& operator[](std::size_t i) { return x[i]; }
    const double& operator[](std::size_t i) const { return x[i]; }

    friend bool operator<(const FilePoint& a, const FilePoint& b)
    {
        for (std::size_t i = 0; i < 3; ++i)
        {
            if (nanLastLess(a.x[i], b.x[i]))
                return true;
            if (nanLastLess(b.x[i], a.x[i]))
                return false;
        }
        return false;
    }

    static bool nanLastLess(double a, double b)
    {
        if (std::isnan(a) || std::isnan(b))
            return !std::isnan(a) && std::isnan(b);
        return a < b;
    }
};

using Facet = std::array<std::size_t, 3>;

struct Soup
{
    std::vector<FilePoint> points;
    std::vector<Facet> facets;
};

[[noreturn]] void fail(const fs::path& file, const std::string& what)
{
    throw InputError(fmt::format("{}: {}", file.string(), what));
}

std::string readBytes(const fs::path& file)
{
    std::error_code ec;
    const fs::file_status status = fs::status(file, ec);
    if (!fs::exists(status))
        fail(file, "STL file not found: expected an ASCII or binary STL file at this path");
    if (fs::is_directory(status))
        fail(file, "is a directory: expected an STL file");
    const std::uintmax_t size = fs::file_size(file, ec);
    std::ifstream in(file, std::ios::binary);
    if (ec || !in)
        fail(file, "cannot open the STL file for reading: expected a readable file");
    std::string bytes(size, '\0');
    if (!in.read(bytes.data(), static_cast<std::streamsize>(size)))
        fail(file, fmt::format("cannot read the STL file: expected {} bytes, read {}", size,
                               in.gcount()));
    return bytes;
}

bool isSpace(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/// Text means no control bytes other than whitespace; a binary STL, even one whose header
/// starts with "solid", practically always has some (zero bytes in the count or the floats).
bool isText(std::string_view bytes)
{
    return std::none_of(bytes.begin(), bytes.end(),
                        [](char c)
                        {
                            const auto u = static_cast<unsigned char>(c);
                            return (u < 0x20 && !isSpace(c)) || u == 0x7f;
                        });
}

std::size_t firstNonSpace(std::string_view bytes)
{
    std::size_t i = 0;
    while (i < bytes.size() && isSpace(bytes[i]))
        ++i;
    return i;
}

/// "solid" as a whole word after optional whitespace, as an ASCII STL begins.
bool beginsWithSolid(std::string_view bytes)
{
    const std::string_view rest = bytes.substr(firstNonSpace(bytes));
    return rest.starts_with("solid") && (rest.size() == 5 || isSpace(rest[5]));
}

std::uint64_t binaryFacetCount(std::string_view bytes)
{
    std::uint64_t count = 0;
    for (std::size_t i = 0; i < 4; ++i) // little-endian, whatever the host
        count |= std::uint64_t{static_cast<unsigned char>(bytes[80 + i])} << (8 * i);
    return count;
}

std::uint64_t binarySize(std::uint64_t count)
{
    return kBinaryHeaderBytes + kBinaryFacetBytes * count;
}

enum class Format
{
    Ascii,
    Binary
};

[[noreturn]] void failBinarySize(const fs::path& file, std::string_view bytes)
{
    const std::uint64_t count = binaryFacetCount(bytes);
    const std::uint64_t expected = binarySize(count);
    const char* what = bytes.size() < expected ? "truncated binary STL" : "not a binary STL";
    fail(file, fmt::format("{}: header says {} triangles ({} bytes expected), file has {} bytes",
                           what, count, expected, bytes.size()));
}

[[noreturn]] void failText(const fs::path& file, std::string_view bytes)
{
    std::string_view word = bytes.substr(firstNonSpace(bytes));
    word = word.substr(0, std::min<std::size_t>(
                              20, std::find_if(word.begin(), word.end(), isSpace) - word.begin()));
    fail(file, fmt::format("not an STL file: text beginning with '{}' instead of 'solid': {}", word,
                           kExpectedStl));
}

/// The size formula decides first: some exporters write "solid" into the binary header, and a
/// text file cannot match it (its count bytes are >= 0x09090909, i.e. a 7.5 GB file).
Format classify(const fs::path& file, std::string_view bytes)
{
    if (bytes.empty())
        fail(file, fmt::format("empty file (0 bytes): {}", kExpectedStl));
    if (firstNonSpace(bytes) == bytes.size())
        fail(file,
             fmt::format("file holds only whitespace ({} bytes): {}", bytes.size(), kExpectedStl));
    if (bytes.size() >= kBinaryHeaderBytes && binarySize(binaryFacetCount(bytes)) == bytes.size())
        return Format::Binary;
    if (isText(bytes))
    {
        if (beginsWithSolid(bytes))
            return Format::Ascii;
        failText(file, bytes);
    }
    if (bytes.size() < kBinaryHeaderBytes)
        fail(file, fmt::format("not an STL file or a truncated binary STL: {} bytes of binary "
                               "data, shorter than the 84-byte binary STL header: {}",
                               bytes.size(), kExpectedStl));
    failBinarySize(file, bytes);
}

bool cgalRead(std::string bytes, Soup& soup)
{
    std::istringstream in(std::move(bytes), std::ios::in | std::ios::binary);
    return CGAL::IO::read_STL(in, soup.points, soup.facets, CGAL::parameters::verbose(false));
}

/// The size is already checked, so only the format choice is left to steer: CGAL tries ASCII
/// first when the data begins with "solid", so the (unused) header's first byte is blanked.
Soup parseBinary(const fs::path& file, std::string bytes)
{
    const std::uint64_t count = binaryFacetCount(bytes);
    bytes[0] = '\0';
    Soup soup;
    if (!cgalRead(std::move(bytes), soup) || soup.facets.size() != count)
        fail(file,
             fmt::format("CGAL could not read the binary STL ({} triangles expected)", count));
    return soup;
}

/// Whitespace-separated words with their line numbers, for the ASCII diagnosis.
class Words
{
  public:
    explicit Words(std::string_view text) : _text(text) {}

    bool next(std::string_view& word)
    {
        while (_pos < _text.size() && isSpace(_text[_pos]))
            _line += _text[_pos++] == '\n' ? 1 : 0;
        if (_pos == _text.size())
            return false;
        const std::size_t start = _pos;
        while (_pos < _text.size() && !isSpace(_text[_pos]))
            ++_pos;
        word = _text.substr(start, _pos - start);
        return true;
    }

    std::size_t line() const { return _line; }

  private:
    std::string_view _text;
    std::size_t _pos = 0;
    std::size_t _line = 1;
};

std::optional<std::string> checkCoordinate(std::string_view word, std::size_t line)
{
    if (word.starts_with('+')) // CGAL accepts a leading '+', from_chars does not
        word.remove_prefix(1);
    double value = 0.0;
    const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec == std::errc::result_out_of_range || (ec == std::errc{} && !std::isfinite(value)))
        return fmt::format("line {}: non-finite vertex coordinate '{}': expected finite numbers",
                           line, word);
    if (ec != std::errc{} || end != word.data() + word.size())
        return fmt::format("line {}: vertex coordinate '{}' is not a number: expected three "
                           "numbers after 'vertex'",
                           line, word);
    return std::nullopt;
}

/// Reads one facet after its 'facet' word, the way CGAL does, and says what is wrong with it.
std::optional<std::string> checkFacet(Words& words, std::size_t index, std::size_t start_line)
{
    std::string_view word;
    int vertices = 0;
    while (words.next(word))
    {
        if (word == "endfacet")
        {
            if (vertices == 3)
                return std::nullopt;
            return fmt::format("facet {} (line {}) has {} vertices: only triangles are supported",
                               index, start_line, vertices);
        }
        if (word == "facet" || word == "solid" || word == "endsolid")
            return fmt::format("facet {} (line {}) is not closed by 'endfacet' before '{}' at "
                               "line {}",
                               index, start_line, word, words.line());
        if (word != "vertex")
            continue; // 'normal', 'outer loop', 'endloop' and the normal carry nothing
        if (++vertices > 3)
            return fmt::format("facet {} (line {}) has more than 3 vertices: only triangles are "
                               "supported",
                               index, start_line);
        for (int k = 0; k < 3 && words.next(word); ++k)
            if (auto problem = checkCoordinate(word, words.line()))
                return problem;
    }
    return fmt::format("truncated ASCII STL: facet {} starting at line {} is cut off before "
                       "'endfacet' (file ends at line {})",
                       index, start_line, words.line());
}

/// Called only when CGAL rejected the text (or found nothing in it): walks the same grammar to
/// name the first problem and its line.
std::string diagnoseAscii(std::string_view text)
{
    Words words(text);
    std::string_view word;
    std::size_t facets = 0;
    std::size_t solid_line = 0;
    bool in_solid = false;
    while (words.next(word))
    {
        if (word == "solid" && in_solid)
            return fmt::format("line {}: 'solid' inside the solid opened at line {}: expected "
                               "'endsolid' first",
                               words.line(), solid_line);
        if (word == "solid")
        {
            in_solid = true;
            solid_line = words.line();
        }
        else if (word == "endsolid")
            in_solid = false;
        else if (word == "facet")
            if (auto problem = checkFacet(words, ++facets, words.line()))
                return *problem;
    }
    if (in_solid && facets == 0)
        return fmt::format("not an STL file or a truncated ASCII STL: 'solid' at line {} is "
                           "followed by no facet and no 'endsolid': {}",
                           solid_line, kExpectedStl);
    if (in_solid)
        return fmt::format("truncated ASCII STL: no 'endsolid' after {} facets: expected "
                           "'endsolid' to close the 'solid' of line {}",
                           facets, solid_line);
    if (facets == 0)
        return "ASCII STL has no triangles: expected at least one facet";
    return fmt::format("malformed ASCII STL: {}", kExpectedStl);
}

Soup parseAscii(const fs::path& file, std::string text)
{
    // CGAL takes "solid" as the ASCII keyword only before ' ', '\r' or '\n'; other whitespace
    // would send it into its binary parser first, which appends garbage before failing.
    const std::size_t after_solid = firstNonSpace(text) + 5;
    if (after_solid < text.size())
        text[after_solid] = ' ';
    Soup soup;
    if (!cgalRead(text, soup) || soup.facets.empty())
        fail(file, diagnoseAscii(text));
    return soup;
}

bool isFinite(const FilePoint& p)
{
    return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

void checkFinite(const fs::path& file, const Soup& soup)
{
    for (std::size_t f = 0; f < soup.facets.size(); ++f)
        for (std::size_t corner : soup.facets[f])
        {
            const FilePoint& p = soup.points[corner];
            if (!isFinite(p))
                fail(file, fmt::format("facet {} of {} has a non-finite vertex coordinate ({}, {}, "
                                       "{}): expected finite numbers",
                                       f + 1, soup.facets.size(), p[0], p[1], p[2]));
        }
}

TriangleMesh toWorld(const fs::path& file, const Soup& soup, const StlOptions& options)
{
    if (soup.points.size() > std::numeric_limits<std::uint32_t>::max())
        fail(file, fmt::format("{} vertices: at most 2^32 - 1 are supported", soup.points.size()));
    TriangleMesh mesh;
    mesh.name = file.string();
    mesh.vertices.reserve(soup.points.size());
    for (const FilePoint& p : soup.points)
    {
        const Vec3 world = options.transform * (options.scale * Vec3(p[0], p[1], p[2]));
        if (!world.allFinite())
            fail(file, fmt::format("vertex ({}, {}, {}) is not finite after scale {} and the "
                                   "transform: expected finite world coordinates",
                                   p[0], p[1], p[2], options.scale));
        mesh.vertices.push_back(world);
    }
    mesh.faces.reserve(soup.facets.size());
    for (const Facet& f : soup.facets)
        mesh.faces.push_back({static_cast<std::uint32_t>(f[0]), static_cast<std::uint32_t>(f[1]),
                              static_cast<std::uint32_t>(f[2])});
    return mesh;
}

double squaredBoxDiagonal(const std::vector<Vec3>& points)
{
    Vec3 lo = points.front();
    Vec3 hi = points.front();
    for (const Vec3& p : points)
    {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    return (hi - lo).squaredNorm();
}

bool isDegenerate(const TriangleMesh& mesh, const std::array<std::uint32_t, 3>& f, double min_area)
{
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2])
        return true;
    const Vec3& a = mesh.vertices[f[0]];
    const double area = 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
    return !(area > min_area); // also catches a zero threshold (all points coincide)
}

/// Drops the vertices only degenerate triangles used: a stray corner would act as a contact
/// vertex that belongs to no surface.
void removeUnusedVertices(TriangleMesh& mesh)
{
    constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> renumber(mesh.vertices.size(), kUnused);
    std::vector<Vec3> kept;
    kept.reserve(mesh.vertices.size());
    for (auto& face : mesh.faces)
        for (std::uint32_t& v : face)
        {
            if (renumber[v] == kUnused)
            {
                renumber[v] = static_cast<std::uint32_t>(kept.size());
                kept.push_back(mesh.vertices[v]);
            }
            v = renumber[v];
        }
    mesh.vertices = std::move(kept);
}

std::size_t dropDegenerate(const fs::path& file, TriangleMesh& mesh)
{
    const double min_area = kDegenerateAreaFraction * squaredBoxDiagonal(mesh.vertices);
    const std::size_t before = mesh.faces.size();
    std::erase_if(mesh.faces, [&](const auto& f) { return isDegenerate(mesh, f, min_area); });
    const std::size_t dropped = before - mesh.faces.size();
    if (mesh.faces.empty())
        fail(file, fmt::format("no triangle left: all {} triangles are degenerate (zero area or a "
                               "repeated vertex): expected a surface with non-zero area",
                               before));
    if (dropped > 0)
    {
        spdlog::warn("{}: dropped {} degenerate triangle(s) of {} (zero area, a repeated vertex, "
                     "or area below {:g} of the bounding-box diagonal squared)",
                     file.string(), dropped, before, kDegenerateAreaFraction);
        removeUnusedVertices(mesh);
    }
    return dropped;
}

Soup parse(const fs::path& file)
{
    std::string bytes = readBytes(file);
    Soup soup = classify(file, bytes) == Format::Binary ? parseBinary(file, std::move(bytes))
                                                        : parseAscii(file, std::move(bytes));
    if (soup.facets.empty())
        fail(file, "STL file has no triangles: expected at least one facet");
    checkFinite(file, soup);
    return soup;
}

} // namespace

TriangleMesh readStl(const std::filesystem::path& file, const StlOptions& options,
                     StlReadReport* report)
{
    if (!(options.scale > 0.0) || !std::isfinite(options.scale))
        fail(file, fmt::format("STL scale must be a positive finite number (file unit in metres), "
                               "got {}",
                               options.scale));
    TriangleMesh mesh = toWorld(file, parse(file), options);
    const std::size_t dropped = dropDegenerate(file, mesh);
    if (report != nullptr)
        report->degenerate_dropped = dropped;
    return mesh;
}

} // namespace stalkdem::mesh
