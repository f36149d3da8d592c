#include "io/csv_writer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

namespace stalkdem::io
{

namespace
{

/// The kept part of an existing file (header included), or nullopt when there is no file.
std::optional<std::string> keptRows(const std::filesystem::path& path, const std::string& header,
                                    const CsvResume& resume)
{
    std::ifstream in(path);
    if (!in)
        return std::nullopt;
    std::string line, kept;
    if (!std::getline(in, line) || line != header)
        throw std::runtime_error(fmt::format("{}: cannot continue this file after the restart: "
                                             "its header differs from this run's columns",
                                             path.string()));
    kept = line + "\n";
    const auto commas = std::count(header.begin(), header.end(), ',');
    while (std::getline(in, line))
    {
        if (std::count(line.begin(), line.end(), ',') != commas)
            continue; // a row cut off by the kill
        std::size_t start = 0;
        for (std::size_t c = 0; c < resume.column && start != std::string::npos; ++c)
        {
            const std::size_t comma = line.find(',', start);
            start = comma == std::string::npos ? comma : comma + 1;
        }
        char* end = nullptr;
        const double v = std::strtod(line.c_str() + start, &end);
        if (end != line.c_str() + start && v <= resume.last)
            kept += line + "\n";
    }
    return kept;
}

} // namespace

CsvWriter::CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns,
                     const std::optional<CsvResume>& resume)
    : _path(path), _columns(columns.size())
{
    const std::string header = fmt::format("{}", fmt::join(columns, ","));
    const auto kept = resume ? keptRows(path, header, *resume) : std::nullopt;
    if (kept)
        writeFileAtomically(path, *kept);
    _file.reset(std::fopen(path.c_str(), kept ? "a" : "w"));
    if (!_file)
        throw std::runtime_error("cannot write " + path.string());
    if (!kept)
        fmt::print(_file.get(), "{}\n", header);
    std::fflush(_file.get());
}

void CsvWriter::row(const std::vector<double>& values)
{
    if (values.size() != _columns)
        throw std::logic_error(fmt::format("{}: row of {} values for {} columns", _path.string(),
                                           values.size(), _columns));
    // {:.17g} round-trips every double exactly.
    fmt::print(_file.get(), "{:.17g}\n", fmt::join(values, ","));
    std::fflush(_file.get());
}

void CsvWriter::rowText(const std::string& line)
{
    fmt::print(_file.get(), "{}\n", line);
    std::fflush(_file.get());
}

void writeFileAtomically(const std::filesystem::path& path, const std::string& text)
{
    const std::filesystem::path tmp = path.string() + ".tmp";
    {
        std::ofstream out(tmp, std::ios::trunc);
        out << text;
        if (!out.flush())
            throw std::runtime_error("cannot write " + tmp.string());
    }
    std::filesystem::rename(tmp, path);
}

} // namespace stalkdem::io
