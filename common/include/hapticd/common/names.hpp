// Enumerators and their names, spelt once in one table and read both ways: `name_of` for logs,
// reports and the wire, `from_name` for configs and commands. One table per enum replaces the
// switch that named it and the second list that parsed it, which had to be kept in step by hand.
//
// A table is a constexpr std::array<Named<E>, N>. Beside it, `static_assert(names_each(table,
// E::kLast))`: every value from 0 to the last enumerator is named exactly once, so an enumerator
// added before the last one without a name fails to compile, as a switch's -Wswitch would. (One
// added after `kLast` is not seen: move the assert's `kLast` when appending.)
//
// Header-only and constexpr: nothing here allocates, so the per-tick path may name a status.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace hapticd::common {

/// One enumerator and the name it is written and read as.
template <class E>
struct Named {
  E value;
  std::string_view name;
};

/// The name of `e` in `table`, or `unknown` when `e` is not in it (a value cast from a number).
template <class E, std::size_t N>
[[nodiscard]] constexpr std::string_view name_of(const std::array<Named<E>, N>& table, E e,
                                                 std::string_view unknown = "unknown") noexcept {
  for (const auto& n : table) {
    if (n.value == e) return n.name;
  }
  return unknown;
}

/// The enumerator `name` names in `table`; nullopt when none does (exact, case-sensitive).
template <class E, std::size_t N>
[[nodiscard]] constexpr std::optional<E> from_name(const std::array<Named<E>, N>& table,
                                                   std::string_view name) noexcept {
  for (const auto& n : table) {
    if (n.name == name) return n.value;
  }
  return std::nullopt;
}

/// True when `table` names each value from 0 to `last` exactly once and nothing else, with no
/// name twice: the compile-time check beside each table.
template <class E, std::size_t N>
[[nodiscard]] constexpr bool names_each(const std::array<Named<E>, N>& table, E last) noexcept {
  if (static_cast<std::size_t>(last) + 1 != N) return false;
  for (std::size_t v = 0; v < N; ++v) {
    int seen = 0;
    for (const auto& n : table)
      seen += static_cast<std::size_t>(n.value) == v ? 1 : 0;
    if (seen != 1) return false;
  }
  for (std::size_t i = 0; i < N; ++i) {
    for (std::size_t j = i + 1; j < N; ++j) {
      if (table[i].name == table[j].name) return false;
    }
  }
  return true;
}

/// For enums numbered 0..N-1 whose names are an array in the same order (joints, sensors): the
/// name of `e`, or `unknown` past the end.
template <class E, std::size_t N>
[[nodiscard]] constexpr std::string_view name_at(const std::array<std::string_view, N>& names, E e,
                                                 std::string_view unknown = "unknown") noexcept {
  const auto i = static_cast<std::size_t>(e);
  return i < N ? names[i] : unknown;
}

/// The enumerator at the position of `name` in `names`; nullopt when it is not there.
template <class E, std::size_t N>
[[nodiscard]] constexpr std::optional<E> from_name_at(const std::array<std::string_view, N>& names,
                                                      std::string_view name) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    if (names[i] == name) return static_cast<E>(i);
  }
  return std::nullopt;
}

}  // namespace hapticd::common
