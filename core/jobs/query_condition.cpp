#include "core/jobs/query_condition.h"

#include <cctype>
#include <cmath>
#include <cstdlib>

#include "core/util/error.h"

namespace stun {
namespace {

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

// Splits on the word "and" (any case) outside quotes.
std::vector<std::string> split_and(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  char quote = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote) {
      if (c == quote) quote = 0;
      cur += c;
      continue;
    }
    if (c == '"' || c == '\'') {
      quote = c;
      cur += c;
      continue;
    }
    const bool word_start = i == 0 || std::isspace(static_cast<unsigned char>(s[i - 1]));
    if (word_start && i + 3 <= s.size() && (s[i] == 'a' || s[i] == 'A') &&
        (s[i + 1] == 'n' || s[i + 1] == 'N') && (s[i + 2] == 'd' || s[i + 2] == 'D') &&
        (i + 3 == s.size() || std::isspace(static_cast<unsigned char>(s[i + 3])))) {
      out.push_back(cur);
      cur.clear();
      i += 2;
      continue;
    }
    cur += c;
  }
  out.push_back(cur);
  return out;
}

const char* op_text(ConditionClause::Op op) {
  switch (op) {
    case ConditionClause::Op::Eq:
      return "=";
    case ConditionClause::Op::Ne:
      return "!=";
    case ConditionClause::Op::Lt:
      return "<";
    case ConditionClause::Op::Le:
      return "<=";
    case ConditionClause::Op::Gt:
      return ">";
    case ConditionClause::Op::Ge:
      return ">=";
  }
  return "?";
}

std::string known_names(const std::vector<Attribute>& attributes) {
  std::string s;
  for (const auto& a : attributes) s += (s.empty() ? "" : ", ") + a.name;
  return s.empty() ? std::string("none: this run has no query attributes") : s;
}

}  // namespace

QueryCondition parse_query_condition(const std::string& text,
                                     const std::vector<Attribute>& attributes) {
  QueryCondition c;
  if (trim(text).empty()) return c;
  for (const std::string& raw : split_and(text)) {
    const std::string clause = trim(raw);
    if (clause.empty()) throw StunError("condition '" + text + "': an empty clause around 'and'");
    const size_t op_at = clause.find_first_of("=!<>");
    if (op_at == std::string::npos || op_at == 0) {
      throw StunError("condition clause '" + clause +
                      "': expected <attribute> <op> <value>, op one of = != < <= > >=");
    }
    ConditionClause cl;
    cl.attribute = trim(clause.substr(0, op_at));
    size_t value_at = op_at + 1;
    const char a = clause[op_at];
    const char b = op_at + 1 < clause.size() ? clause[op_at + 1] : '\0';
    if (a == '=') {
      cl.op = ConditionClause::Op::Eq;
      if (b == '=') ++value_at;
    } else if (a == '!' && b == '=') {
      cl.op = ConditionClause::Op::Ne;
      ++value_at;
    } else if (a == '<') {
      cl.op = b == '=' ? ConditionClause::Op::Le : ConditionClause::Op::Lt;
      if (b == '=') ++value_at;
    } else if (a == '>') {
      cl.op = b == '=' ? ConditionClause::Op::Ge : ConditionClause::Op::Gt;
      if (b == '=') ++value_at;
    } else {
      throw StunError("condition clause '" + clause + "': unknown operator");
    }
    std::string value = trim(clause.substr(value_at));
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
        value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    if (value.empty()) throw StunError("condition clause '" + clause + "': no value");
    cl.text = value;
    const Attribute* attr = find_attribute(attributes, cl.attribute);
    if (!attr) {
      throw StunError("condition clause '" + clause + "': no query attribute '" + cl.attribute +
                      "' (known: " + known_names(attributes) + ")");
    }
    if (attr->is_text()) {
      if (cl.op != ConditionClause::Op::Eq && cl.op != ConditionClause::Op::Ne) {
        throw StunError("condition clause '" + clause + "': '" + cl.attribute +
                        "' is text, so only = and != apply");
      }
    } else {
      char* end = nullptr;
      cl.number = std::strtod(value.c_str(), &end);
      if (end == value.c_str() || *end != '\0') {
        throw StunError("condition clause '" + clause + "': '" + cl.attribute +
                        "' is a number, and '" + value + "' is not");
      }
    }
    c.clauses.push_back(std::move(cl));
  }
  return c;
}

std::vector<char> match_query_condition(const QueryCondition& c,
                                        const std::vector<Attribute>& attributes,
                                        int64_t num_queries) {
  std::vector<char> pass(size_t(num_queries), 1);
  for (const ConditionClause& cl : c.clauses) {
    const Attribute* a = find_attribute(attributes, cl.attribute);
    if (!a) throw StunError("no query attribute '" + cl.attribute + "'");
    if (int64_t(a->size()) != num_queries) {
      throw StunError("query attribute '" + cl.attribute + "' has " + std::to_string(a->size()) +
                      " values for " + std::to_string(num_queries) + " queries");
    }
    for (size_t q = 0; q < pass.size(); ++q) {
      if (!pass[q]) continue;
      bool ok;
      if (a->is_text()) {
        const bool eq = a->labels[q] == cl.text;
        ok = cl.op == ConditionClause::Op::Eq ? eq : !eq;
      } else {
        const double v = a->numbers[q];
        switch (cl.op) {
          case ConditionClause::Op::Eq:
            ok = v == cl.number;
            break;
          case ConditionClause::Op::Ne:
            ok = std::isfinite(v) && v != cl.number;
            break;
          case ConditionClause::Op::Lt:
            ok = v < cl.number;
            break;
          case ConditionClause::Op::Le:
            ok = v <= cl.number;
            break;
          case ConditionClause::Op::Gt:
            ok = v > cl.number;
            break;
          default:
            ok = v >= cl.number;
            break;
        }
      }
      pass[q] = ok ? 1 : 0;
    }
  }
  return pass;
}

std::string to_string(const QueryCondition& c) {
  std::string s;
  for (const auto& cl : c.clauses) {
    if (!s.empty()) s += " and ";
    s += cl.attribute + " " + op_text(cl.op) + " " + cl.text;
  }
  return s;
}

}  // namespace stun
