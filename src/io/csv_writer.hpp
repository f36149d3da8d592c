#pragma once
/// \file
/// Minimal CSV writer with full double precision; flushes each row so a killed run keeps
/// everything written so far.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace stalkdem::io
{

/// Continue an existing file after a restart: keep the header and the rows whose value in
/// `column` is at most `last` (the rows a killed run wrote after its checkpoint go), then append.
struct CsvResume
{
    std::size_t column = 0;
    double last = 0;
};

class CsvWriter
{
  public:
    /// Creates (truncates) the file, or continues it with `resume` when it exists; throws
    /// std::runtime_error naming the file when it cannot be written or its header differs.
    CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns,
              const std::optional<CsvResume>& resume = std::nullopt);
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
