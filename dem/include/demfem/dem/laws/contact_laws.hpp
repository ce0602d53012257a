#pragma once
// The contact laws the engine runs (contact_law.hpp says what a law provides). Adding a law: its header,
// and its name in the list below; the `contact_law` key, its parameter keys, the force pass, the wall
// contacts, the stable step, the energy and the loading rate pick it up from here.
#include <cstddef>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "demfem/dem/laws/hertz_mindlin.hpp"
#include "demfem/dem/laws/linear_contact.hpp"

namespace demfem::dem {

/// The parameters of every law of Laws (so that keys may be set in any order) and which law runs.
template <class... Laws>
class ContactLawSet {
 public:
  static constexpr std::size_t kCount = sizeof...(Laws);

  template <class Law>
  typename Law::Params& of() {
    return std::get<typename Law::Params>(params_);
  }
  template <class Law>
  const typename Law::Params& of() const {
    return std::get<typename Law::Params>(params_);
  }
  std::size_t selected() const { return selected_; }
  const char* selected_name() const { return names()[selected_]; }
  /// Throws InputError naming the laws there are.
  void select(const std::string& name) {
    std::string known;
    for (std::size_t k = 0; k < kCount; ++k) {
      if (name == names()[k]) {
        selected_ = k;
        return;
      }
      known += (known.empty() ? "" : ", ") + std::string(names()[k]);
    }
    throw InputError("dem parameter contact_law = '" + name + "' is not one of " + known);
  }
  static std::vector<const char*> names() { return {Laws::kName...}; }

  /// f(Law{}, params) for the selected law.
  template <class F>
  decltype(auto) visit(F&& f) const {
    return visit_from<0, Laws...>(std::forward<F>(f));
  }
  /// f(Law{}, params) for every law, in list order.
  template <class F>
  void for_each(F&& f) {
    (f(Laws{}, of<Laws>()), ...);
  }
  template <class F>
  void for_each(F&& f) const {
    (f(Laws{}, of<Laws>()), ...);
  }

 private:
  template <std::size_t K, class Law, class... Rest, class F>
  decltype(auto) visit_from(F&& f) const {
    if constexpr (sizeof...(Rest) == 0) {
      return f(Law{}, of<Law>());
    } else {
      if (selected_ == K) return f(Law{}, of<Law>());
      return visit_from<K + 1, Rest...>(std::forward<F>(f));
    }
  }

  std::tuple<typename Laws::Params...> params_;
  std::size_t selected_ = 0;
};

/// The registry: the first law is the default (Table 1's linear contact).
using ContactLaws = ContactLawSet<LinearContactLaw, HertzMindlinLaw>;

}  // namespace demfem::dem
