#pragma once
/// \file
/// Name lookup over the alternatives of a model variant: each alternative exposes a static
/// `name`, so registering a model is adding it to its variant's type list.

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace stalkdem
{

template <class Variant> std::optional<Variant> makeByName(std::string_view name)
{
    std::optional<Variant> found;
    [&]<std::size_t... I>(std::index_sequence<I...>)
    {
        ((std::variant_alternative_t<I, Variant>::name == name
              ? void(found.emplace(std::in_place_index<I>))
              : void()),
         ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
    return found;
}

template <class Variant> std::vector<std::string> namesOf()
{
    std::vector<std::string> out;
    [&]<std::size_t... I>(std::index_sequence<I...>)
    {
        (out.emplace_back(std::variant_alternative_t<I, Variant>::name), ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
    return out;
}

} // namespace stalkdem
