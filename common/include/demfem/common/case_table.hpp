#pragma once
// The one reader of case files (issue 15): a case is parsed once into a CaseDocument, and each module reads
// the table it owns from it with a TableReader, which gives typed values, names the key in every error
// (`dem.density`, `mesh.cell_size`) and refuses the keys nobody read. A validate run parses its resolved case
// once and hands the same document to the validation, DEM, mesh and FEM readers.
#include <array>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "demfem/common/case_point.hpp"

namespace demfem {

/// Reads typed values from one TOML table and refuses keys nobody asked for.
class TableReader {
 public:
  /// `where` prefixes every key in messages ("" for the document's top level).
  TableReader(const toml::table& table, std::string where) : table_(&table), where_(std::move(where)) {}

  /// The node at key (marks it read), or nullptr.
  const toml::node* find(const std::string& key);
  bool has(const std::string& key) const { return table_->contains(key); }
  /// Finite numbers only: a NaN or an infinity is an InputError naming the key.
  double number(const std::string& key, double fallback);
  /// A whole number in [least, most].
  long long integer(const std::string& key, long long fallback, long long least, long long most);
  std::string string(const std::string& key, const std::string& fallback);
  bool boolean(const std::string& key, bool fallback);
  /// An array of finite numbers (empty when absent).
  std::vector<double> numbers(const std::string& key);
  /// A sub-table (nullptr when absent; an InputError when the key holds something else).
  const toml::table* table(const std::string& key);
  /// Every key of the table, in file order.
  std::vector<std::string> keys() const;
  /// Throws for the first key that was never looked up.
  void reject_unknown() const;
  std::string name(const std::string& key) const { return where_.empty() ? key : where_ + "." + key; }

 private:
  const toml::table* table_;
  std::string where_;
  std::set<std::string> seen_;
};

/// A case file parsed once. Its top-level entries are checked against the tables a case may hold, so that a
/// typo such as [demm] is an error rather than a table silently ignored.
class CaseDocument {
 public:
  /// Throws InputError "path:line: what" for a file that is missing or not TOML, or names an unknown entry.
  explicit CaseDocument(const std::string& path);
  /// The same for a file of another kind (a study) that may hold only `entries`; `kind` names it in messages.
  CaseDocument(const std::string& path, const std::vector<std::string>& entries, const std::string& kind);
  const std::string& path() const { return path_; }
  const toml::table& root() const { return root_; }
  /// The table `name`: nullptr when absent, an InputError when the entry is no table.
  const toml::table* table(const std::string& name) const;

 private:
  std::string path_;
  toml::table root_;
};

/// One `--set KEY=VALUE` (the form of `demfem dem --set` and `validate --set`): the key, and the value as a
/// TOML value (2e6, true, [1, 2], "text"; a bare word that is not TOML is taken as a string), in a table under
/// the key "value". Throws InputError for a malformed assignment or value.
struct Assignment {
  std::string key;
  toml::table holder;
  const toml::node& value() const { return *holder.get("value"); }
};
Assignment parse_assignment(const std::string& text);

/// The image box the case's [geometry] states, in voxels: `crop`'s size, else `dims`, else a generator's `size`
/// (100 when absent); none for an image whose own header holds its size.
std::optional<std::array<double, 3>> case_geometry_box(const CaseDocument& document);

/// The `[points]` table (empty when absent); each entry needs three finite coordinates. Errors name the file.
/// `units = "voxels"` (default) or `"box_fraction"`: coordinates as fractions 0..1 of case_geometry_box, so that a
/// case keeps its points' places on an image of another size (a user's rock, a crop); an InputError when the
/// case states no box. `clearance` is validate's (how near the solid's surface a point may stay), not a point.
std::vector<CasePoint> read_case_points(const CaseDocument& document);

}  // namespace demfem
