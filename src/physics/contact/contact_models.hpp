#pragma once
/// \file
/// Registry of contact models. Adding a model: write physics/contact/<name>.hpp with a struct
/// exposing `name` and `evaluate(PairProperties, ContactInput, history)`, include it here and
/// add it to ContactModel. The pair loop is instantiated per alternative (std::visit once per
/// step, outside the loop), so dispatch costs nothing per contact.

#include "physics/contact/hertz_mindlin.hpp"

#include <variant>

namespace stalkdem::physics
{

using ContactModel = std::variant<HertzMindlin>;

} // namespace stalkdem::physics
