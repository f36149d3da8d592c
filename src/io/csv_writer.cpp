#include "io/csv_writer.hpp"

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>

namespace stalkdem::io
{

CsvWriter::CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns)
    : _file(std::fopen(path.c_str(), "w")), _path(path), _columns(columns.size())
{
    if (!_file)
        throw std::runtime_error("cannot write " + path.string());
    fmt::print(_file.get(), "{}\n", fmt::join(columns, ","));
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
