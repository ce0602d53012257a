#include "demfem/validation/resolved_case.hpp"

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"

namespace demfem::validation {
namespace {

namespace fs = std::filesystem;

void set_dotted(toml::table& root, const std::string& key, const toml::node& value) {
  toml::table* table = &root;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw InputError(fmt::format("malformed key '{}'", key));
    if (dot == std::string::npos) {
      // A table gives way only to a table (--set spheres.reference={eps=1}), never to a value (--set dem=3).
      if (const toml::node* existing = table->get(part); existing && existing->is_table() && !value.is_table())
        throw InputError(fmt::format("'{}' is a table, not a value", key));
      table->insert_or_assign(part, value);
      return;
    }
    toml::node* next = table->get(part);
    if (!next) {
      table->insert_or_assign(part, toml::table{});
      next = table->get(part);
    }
    if (!next->is_table()) throw InputError(fmt::format("'{}' is not a table in '{}'", part, key));
    table = next->as_table();
    start = dot + 1;
  }
}

/// A quoted dotted key naming a table ("spheres.reference" = {eps = 1}) as the nested tables it names.
toml::table nested(const std::string& dotted, const toml::table& value) {
  toml::table inner = value;
  std::string path = dotted;
  for (std::size_t dot; (dot = path.rfind('.')) != std::string::npos; path.erase(dot)) {
    const std::string part = path.substr(dot + 1);
    if (part.empty()) throw InputError(fmt::format("malformed key '{}'", dotted));
    toml::table outer;
    outer.insert_or_assign(part, std::move(inner));
    inner = std::move(outer);
  }
  if (path.empty()) throw InputError(fmt::format("malformed key '{}'", dotted));
  toml::table root;
  root.insert_or_assign(path, std::move(inner));
  return root;
}

/// Deep merge: sub-tables of `overrides` merge into the matching tables of `target`; values (and
/// quoted dotted keys such as "mesh.facet_size") replace.
void merge(toml::table& target, const toml::table& overrides) {
  for (const auto& [key_view, value] : overrides) {
    const std::string key(key_view.str());
    if (const toml::table* sub = value.as_table(); sub && key.find('.') != std::string::npos) {
      merge(target, nested(key, *sub));
    } else if (sub) {
      toml::node* existing = target.get(key);
      if (!existing) {
        target.insert_or_assign(key, toml::table{});
        existing = target.get(key);
      }
      if (!existing->is_table()) throw InputError(fmt::format("'{}' is a value, not a table", key));
      merge(*existing->as_table(), *sub);
    } else {
      set_dotted(target, key, value);
    }
  }
}

}  // namespace

std::string in_users_terms(std::string message, const std::string& resolved_path, const std::string& case_path, bool quick,
                           bool overrides) {
  const std::string user = case_path + (quick ? " with [quick]" : "") + (overrides ? " with its --set values" : "");
  for (std::size_t at; (at = message.find(resolved_path)) != std::string::npos;) message.replace(at, resolved_path.size(), user);
  return message;
}

void write_resolved_case(const std::string& case_path, bool quick, const std::vector<std::string>& assignments,
                         const std::string& out_path) {
  if (!fs::exists(case_path)) throw InputError(fmt::format("case file {} does not exist", case_path));
  toml::table root;
  try {
    root = toml::parse_file(case_path);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}: {}", case_path, e.source().begin.line, e.description()));
  }
  // Paths in the case are relative to the case file; the resolved file lives elsewhere. A case's image is
  // [geometry] path, a study's rocks are [rocks.NAME] path.
  // The case's folder with its links resolved first: a shipped case is reached through build/share/demfem/cases
  // (a link to the sources), and "../" must climb from where the file really is.
  const fs::path folder = fs::weakly_canonical(fs::absolute(fs::path(case_path)).parent_path());
  const auto make_absolute = [&](toml::table* table) {
    if (!table) return;
    if (auto path = (*table)["path"].value<std::string>(); path && fs::path(*path).is_relative())
      table->insert_or_assign("path", (folder / *path).lexically_normal().string());
  };
  make_absolute(root["geometry"].as_table());
  if (toml::table* rocks = root["rocks"].as_table())
    for (auto& [name, rock] : *rocks) make_absolute(rock.as_table());
  if (quick && !root.get("quick"))
    throw InputError(fmt::format("{}: --quick needs a [quick] table in the case (what a quick run changes)", case_path));
  if (const toml::node* quick_node = root.get("quick")) {
    const toml::table* quick_table = quick_node->as_table();
    if (!quick_table) throw InputError(fmt::format("{}: quick must be a table", case_path));
    if (quick) {
      const toml::table copy = *quick_table;
      try {
        merge(root, copy);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: [quick]: {}", case_path, e.what()));
      }
    }
    root.erase("quick");
  }
  for (const std::string& assignment : assignments) {
    const Assignment parsed = parse_assignment(assignment);
    try {
      set_dotted(root, parsed.key, parsed.value());
    } catch (const InputError& e) {
      throw InputError(fmt::format("--set {}: {}", assignment, e.what()));
    }
  }
  std::ofstream out(out_path);
  if (!out) throw InputError(fmt::format("cannot write {}", out_path));
  out << "# resolved from " << fs::absolute(case_path).string() << (quick ? " with [quick]" : "") << "\n" << root << "\n";
  if (!out) throw InputError(fmt::format("cannot write {}", out_path));
}

}  // namespace demfem::validation
