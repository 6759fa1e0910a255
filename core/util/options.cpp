#include "core/util/options.h"

#include <sstream>

#include "core/util/error.h"

namespace stun {

namespace {

template <class T>
std::string number_text(T v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

void OptionDocs::text(const OptionDoc& doc, std::string& field) {
  entries_.push_back({doc, field});
}

void OptionDocs::path(const OptionDoc& doc, std::filesystem::path& field) {
  entries_.push_back({doc, field.string()});
}

void OptionDocs::integer(const OptionDoc& doc, int64_t& field) {
  entries_.push_back({doc, number_text(field)});
}

void OptionDocs::integer(const OptionDoc& doc, int& field) {
  entries_.push_back({doc, number_text(field)});
}

void OptionDocs::real(const OptionDoc& doc, double& field) {
  entries_.push_back({doc, number_text(field)});
}

void OptionDocs::flag(const OptionDoc& doc, bool& field) {
  entries_.push_back({doc, field ? "true" : "false"});
}

void OptionDocs::texts(const OptionDoc& doc, std::vector<std::string>& field) {
  std::string joined;
  for (const auto& v : field) joined += (joined.empty() ? "" : ",") + v;
  entries_.push_back({doc, joined});
}

const OptionDocs::Entry& OptionDocs::at(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.doc.name == name) return e;
  throw StunError("no option '--" + name + "' is described");
}

}  // namespace stun
