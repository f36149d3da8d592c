#pragma once
/// \file
/// Minimal CSV writer with full double precision; flushes each row so a killed run keeps
/// everything written so far.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace stalkdem::io
{

class CsvWriter
{
  public:
    CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns);
    void row(const std::vector<double>& values);
    void rowText(const std::string& line); ///< pre-formatted row without newline

  private:
    struct Closer
    {
        void operator()(std::FILE* f) const { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, Closer> _file;
    std::filesystem::path _path;
    std::size_t _columns;
};

/// Writes `text` to `path` atomically (temporary file, then rename).
void writeFileAtomically(const std::filesystem::path& path, const std::string& text);

} // namespace stalkdem::io
