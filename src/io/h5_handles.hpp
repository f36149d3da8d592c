#pragma once
/// \file
/// Move-only owners for HDF5 identifiers. Every hid_t that the output code opens lives in one
/// of these, so an exception thrown half way through a snapshot still closes what was opened
/// and the file is never left locked or half described by dangling ids.

#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace stalkdem::h5
{

/// Owns one HDF5 identifier and releases it with \p Close. The close function is a template
/// argument so each kind of id (file, group, ...) is its own type and cannot be closed with
/// the wrong H5Xclose.
template <herr_t (*Close)(hid_t)> class Handle
{
  public:
    Handle() = default;
    /// Takes ownership of \p id; a negative id (an HDF5 failure) is stored as "no id".
    explicit Handle(hid_t id) noexcept : id_(id < 0 ? H5I_INVALID_HID : id) {}
    ~Handle() { reset(); }

    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
    Handle& operator=(Handle&& other) noexcept
    {
        if (this != &other)
        {
            reset();
            id_ = std::exchange(other.id_, H5I_INVALID_HID);
        }
        return *this;
    }

    hid_t get() const noexcept { return id_; }
    bool valid() const noexcept { return id_ >= 0; }
    explicit operator bool() const noexcept { return valid(); }

    /// Closes now and reports the status: closing a file flushes it, so a caller that must
    /// know the data reached the disk calls close() instead of relying on the destructor.
    herr_t close() noexcept
    {
        const herr_t status = valid() ? Close(id_) : 0;
        id_ = H5I_INVALID_HID;
        return status;
    }

    /// Closes and ignores the status (destructor path, where nothing can be reported).
    void reset() noexcept { static_cast<void>(close()); }

  private:
    hid_t id_ = H5I_INVALID_HID;
};

using File = Handle<H5Fclose>;
using Group = Handle<H5Gclose>;
using Dataset = Handle<H5Dclose>;
using Dataspace = Handle<H5Sclose>;
using Attribute = Handle<H5Aclose>;
using Datatype = Handle<H5Tclose>;
using PropList = Handle<H5Pclose>;

/// Text of the innermost entries of the current HDF5 error stack. Automatic printing is
/// switched off (H5Eset_auto2) so that errors reach the user once, inside our exception.
inline std::string error_stack_text()
{
    std::string text;
    const auto append = [](unsigned depth, const H5E_error2_t* err, void* out) -> herr_t
    {
        auto& s = *static_cast<std::string*>(out);
        if (depth < 3 && err->desc != nullptr && err->desc[0] != '\0')
        {
            s += s.empty() ? "" : "; ";
            s += err->desc;
        }
        return 0;
    };
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, append, &text);
    return text.empty() ? std::string("no HDF5 error detail") : text;
}

/// Builds the message for a failed HDF5 call: what we tried, on which file, and why.
inline std::string error_message(std::string_view what, std::string_view path)
{
    std::string msg = "HDF5: cannot ";
    msg += what;
    msg += " (file '";
    msg += path;
    msg += "'): ";
    for (const char c : error_stack_text())
    {
        msg += c == '\n' ? ' ' : c; // HDF5's details carry line breaks; keep one line
    }
    return msg;
}

/// Throws std::runtime_error naming the file when an HDF5 call failed.
inline void check(herr_t status, std::string_view what, const std::filesystem::path& path)
{
    if (status < 0)
        throw std::runtime_error(error_message(what, path.string()));
}

/// Wraps a new HDF5 id in its handle type H; throws like check() when the call failed.
template <class H> H checked(hid_t id, std::string_view what, const std::filesystem::path& path)
{
    if (id < 0)
        throw std::runtime_error(error_message(what, path.string()));
    return H{id};
}

/// Name of the group of one output step: "step_" and the step, zero-padded to 10 digits.
inline std::string step_group_name(std::int64_t step)
{
    std::string digits = std::to_string(step);
    if (digits.size() < 10)
        digits.insert(0, 10 - digits.size(), '0');
    return "step_" + digits;
}

/// Step of a name that step_group_name() writes, or -1 for any other name (at most 18
/// digits, so the number cannot overflow).
inline std::int64_t step_of_group(const std::string& name)
{
    constexpr std::string_view prefix = "step_";
    if (!name.starts_with(prefix) || name.size() > prefix.size() + 18)
        return -1;
    std::int64_t step = 0;
    for (const char c : name.substr(prefix.size()))
    {
        if (c < '0' || c > '9')
            return -1;
        step = 10 * step + (c - '0');
    }
    return step_group_name(step) == name ? step : -1; // the canonical, zero-padded spelling only
}

/// Names of the links in \p group, in name order.
inline std::vector<std::string> link_names(hid_t group, const std::filesystem::path& path)
{
    H5G_info_t info{};
    check(H5Gget_info(group, &info), "list groups", path);
    std::vector<std::string> names;
    for (hsize_t i = 0; i < info.nlinks; ++i)
    {
        const auto length =
            H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
        check(length < 0 ? -1 : 0, "list groups", path);
        std::vector<char> buffer(static_cast<std::size_t>(length) + 1, '\0');
        check(H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, buffer.data(),
                                 buffer.size(), H5P_DEFAULT) < 0
                  ? -1
                  : 0,
              "list groups", path);
        names.emplace_back(buffer.data());
    }
    return names;
}

} // namespace stalkdem::h5
