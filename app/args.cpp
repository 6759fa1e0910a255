#include "app/args.h"

#include <iostream>
#include <sstream>

#include "core/util/error.h"

namespace stun::cli {

Args::Args(std::string command, std::string usage, std::string summary,
           std::vector<OptionSpec> options)
    : command_(std::move(command)),
      usage_(std::move(usage)),
      summary_(std::move(summary)),
      options_(std::move(options)) {
  options_.push_back({"threads", "N", "threads for BLAS/LibTorch/OpenMP (default: all cores)"});
  options_.push_back({"device", "auto|cpu|cuda",
                      "where models train and embed (default auto: CUDA when available)"});
  options_.push_back({"help", "", "show this help"});
}

const OptionSpec* Args::find(const std::string& name) const {
  for (const auto& o : options_) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

bool Args::parse(const std::vector<std::string>& argv) {
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--") {
      positionals_.insert(positionals_.end(), argv.begin() + long(i) + 1, argv.end());
      break;
    }
    if (a.rfind("--", 0) != 0 || a.size() == 2) {
      positionals_.push_back(a);
      continue;
    }
    std::string name = a.substr(2), value;
    bool inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const OptionSpec* spec = find(name);
    if (!spec) {
      throw StunError("stun " + command_ + ": unknown option '--" + name + "' (see 'stun " +
                      command_ + " --help')");
    }
    if (name == "help") {
      std::cout << help();
      return false;
    }
    if (spec->value.empty()) {
      if (inline_value)
        throw StunError("stun " + command_ + ": option '--" + name + "' takes no value");
      value = "1";
    } else if (!inline_value) {
      if (i + 1 >= argv.size()) {
        throw StunError("stun " + command_ + ": option '--" + name + "' needs a value (" +
                        spec->value + ")");
      }
      value = argv[++i];
    }
    auto& slot = values_[name];
    if (!slot.empty() && !spec->repeatable) {
      throw StunError("stun " + command_ + ": option '--" + name + "' given twice");
    }
    slot.push_back(value);
  }
  return true;
}

bool Args::has(const std::string& name) const { return values_.count(name) > 0; }

std::optional<std::string> Args::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second.back();
}

std::vector<std::string> Args::get_all(const std::string& name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

std::string Args::get_or(const std::string& name, const std::string& fallback) const {
  return get(name).value_or(fallback);
}

double Args::get_double(const std::string& name, double fallback) const {
  auto v = get(name);
  if (!v) return fallback;
  try {
    size_t used = 0;
    double d = std::stod(*v, &used);
    if (used == v->size()) return d;
  } catch (const std::exception&) {
  }
  throw StunError("stun " + command_ + ": option '--" + name + "' expects a number, got '" + *v +
                  "'");
}

int64_t Args::get_int(const std::string& name, int64_t fallback) const {
  auto v = get(name);
  if (!v) return fallback;
  try {
    size_t used = 0;
    long long d = std::stoll(*v, &used);
    if (used == v->size()) return d;
  } catch (const std::exception&) {
  }
  throw StunError("stun " + command_ + ": option '--" + name + "' expects an integer, got '" + *v +
                  "'");
}

std::string Args::help() const {
  std::ostringstream out;
  out << "usage: " << usage_ << "\n\n" << summary_ << "\n\noptions:\n";
  size_t width = 0;
  for (const auto& o : options_) width = std::max(width, o.name.size() + o.value.size() + 3);
  for (const auto& o : options_) {
    std::string left = "--" + o.name + (o.value.empty() ? "" : " " + o.value);
    out << "  " << left << std::string(width + 2 - left.size(), ' ') << o.help
        << (o.repeatable ? " (repeatable)" : "") << "\n";
  }
  return out.str();
}

std::vector<int> parse_int_list(const std::string& text, const std::string& option) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      int v = std::stoi(item, &used);
      if (used != item.size() || v < 1) throw std::invalid_argument("");
      out.push_back(v);
    } catch (const std::exception&) {
      throw StunError("option '--" + option + "' expects positive integers like 1,5,10, got '" +
                      text + "'");
    }
  }
  if (out.empty()) throw StunError("option '--" + option + "' is empty");
  return out;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    size_t comma = s.find(',', start);
    if (comma == std::string::npos) comma = s.size();
    if (comma > start) out.push_back(s.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

}  // namespace stun::cli
