#pragma once
// Raw binary (de)serialisation of trivially copyable values and arrays for checkpoints (private to dem/).
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "demfem/common/error.hpp"

namespace demfem::dem::binary {

template <class T>
void write_value(std::ostream& out, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
void read_value(std::istream& in, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  in.read(reinterpret_cast<char*>(&v), sizeof v);
  if (!in) throw InputError("checkpoint is truncated");
}

template <class T>
void write_vector(std::ostream& out, const std::vector<T>& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  write_value(out, static_cast<std::uint64_t>(v.size()));
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
}

template <class T>
void read_vector(std::istream& in, std::vector<T>& v) {
  std::uint64_t n = 0;
  read_value(in, n);
  if (n > (std::uint64_t{1} << 40) / sizeof(T)) throw InputError("checkpoint is corrupt");
  v.resize(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw InputError("checkpoint is truncated");
}

inline void write_string(std::ostream& out, const std::string& s) {
  write_vector(out, std::vector<char>(s.begin(), s.end()));
}

inline std::string read_string(std::istream& in) {
  std::vector<char> chars;
  read_vector(in, chars);
  return {chars.begin(), chars.end()};
}

}  // namespace demfem::dem::binary
