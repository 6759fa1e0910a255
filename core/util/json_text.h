#pragma once
// JSON as text, whatever its strings hold. nlohmann's dump() throws on a
// string that is not UTF-8, and names come from files (a dataset name in a
// run file, a value in a sidecar); here such bytes become U+FFFD instead.
// JSON escapes the C0 controls of its strings itself; DEL, the C1 controls
// and the bidirectional characters are escaped here (json_escape_invisible),
// so the text is inert in a terminal; `ascii` escapes every other non-ASCII
// character too. Header-only, for the targets that link nlohmann_json.

#include <string>

#include <nlohmann/json.hpp>

#include "core/util/text.h"

namespace stun {

template <class Json>
std::string json_text(const Json& j, int indent = -1, bool ascii = false) {
  return json_escape_invisible(j.dump(indent, ' ', ascii, Json::error_handler_t::replace));
}

}  // namespace stun
