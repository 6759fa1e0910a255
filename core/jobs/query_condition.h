#pragma once
// Conditions on the per-query attributes, as typed into the GUI's query
// browser: clauses joined by "and",
// each "<attribute> <op> <value>" with op one of = == != < <= > >=. Text
// attributes take = and != (the value may be quoted); numbers every op. An
// unknown value (NaN) matches no clause. Examples:
//   night = 1 and view_direction = Sideways
//   haze > 0.3
//   limited_view != none

#include <cstdint>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"

namespace stun {

struct ConditionClause {
  enum class Op { Eq, Ne, Lt, Le, Gt, Ge };
  std::string attribute;
  Op op = Op::Eq;
  std::string text;   // the value as written (unquoted)
  double number = 0;  // the value as a number (numeric attributes)
};

struct QueryCondition {
  std::vector<ConditionClause> clauses;  // all must hold; none: every query
  bool empty() const { return clauses.empty(); }
};

// Parses `text` against `attributes` (the query attributes). Throws
// StunError naming the clause at fault: an unknown attribute (listing the
// known ones), an unknown operator, an order operator on text, a value that
// is not a number for a numeric attribute.
QueryCondition parse_query_condition(const std::string& text,
                                     const std::vector<Attribute>& attributes);

// 1 for each query that satisfies every clause.
std::vector<char> match_query_condition(const QueryCondition& c,
                                        const std::vector<Attribute>& attributes,
                                        int64_t num_queries);

// The condition as canonical text ("night = 1 and haze > 0.3").
std::string to_string(const QueryCondition& c);

}  // namespace stun
