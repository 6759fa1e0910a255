#include "core/model/presets.h"

#include <sstream>
#include <type_traits>

#include "core/model/backbone.h"
#include "core/util/error.h"
#include "core/util/json_text.h"

namespace stun {

namespace {

Preset paper_preset() {
  Preset p;
  p.name = "paper";
  p.backbone = "resnet50";
  p.input_size = 200;
  p.learning_rate = 1e-5;
  p.lr_decay = 0.99;
  p.weight_decay = 1e-3;
  p.epochs = 30;  // pytorch-NetVLAD's default; early stopping usually ends training sooner
  p.batch_size = 8;
  p.early_stopping_patience = 10;
  p.mining_random_negatives = 1000;
  p.mining_nearest = 100;
  p.negatives_per_tuple = 10;
  p.student_learning_rate = 1e-5;
  p.student_epochs = 40;  // the released code's best-ECE epoch is around 30-35
  p.student_batch_size = 32;
  return p;
}

// From scratch on two CPU cores: a small net needs a much larger step than
// fine-tuning ImageNet weights, and less weight decay. Sized so that `stun
// demo` (synth + teacher + student + embedding + report) stays under 10
// minutes on two cores while the teacher reaches the paper's regime (test
// recall@1 0.50-0.70 on the demo city): 64 px inputs, 4 negatives per tuple
// (6 images per tuple instead of 12), 8 teacher epochs with a steep decay
// (0.75 per epoch) and 6 student epochs. Chosen on the validation split of
// the demo city (seed 1; docs/results/student_uncertainty.md, section 1): at a constant
// rate (decay 0.97) the teacher's validation recall@1 stalls near 0.3 after 5
// epochs; decaying it lets it climb to 0.45-0.49 by epochs 8-10; 96 px costs
// 2.4x the time per epoch and did not learn faster; a third fewer tuples per
// epoch did not pay for itself. The student, started from the teacher's
// initial weights, comes within 0.01 of the teacher's validation recall@1
// by its fifth or sixth epoch.
Preset cpu_preset() {
  Preset p;
  p.name = "cpu";
  p.backbone = "small";
  p.input_size = 64;
  p.learning_rate = 1e-3;
  p.lr_decay = 0.75;
  p.weight_decay = 1e-4;
  p.epochs = 8;
  p.batch_size = 8;
  p.early_stopping_patience = 3;
  p.mining_random_negatives = 500;
  p.mining_nearest = 50;
  p.negatives_per_tuple = 4;
  p.student_learning_rate = 1e-3;
  p.student_epochs = 6;
  p.student_batch_size = 32;
  return p;
}

// For tests and smoke runs: seconds, not minutes.
Preset tiny_preset() {
  Preset p = cpu_preset();
  p.name = "tiny";
  p.input_size = 64;
  p.lr_decay = 0.99;
  p.epochs = 2;
  p.batch_size = 4;
  p.early_stopping_patience = 2;
  p.mining_random_negatives = 50;
  p.mining_nearest = 20;
  p.negatives_per_tuple = 5;
  p.student_epochs = 2;
  p.student_batch_size = 8;
  return p;
}

// Calls f(name, field) for every field, in declaration order.
template <typename P, typename F>
void for_each_field(P& p, F&& f) {
  f("name", p.name);
  f("backbone", p.backbone);
  f("input_size", p.input_size);
  f("learning_rate", p.learning_rate);
  f("lr_decay", p.lr_decay);
  f("weight_decay", p.weight_decay);
  f("epochs", p.epochs);
  f("batch_size", p.batch_size);
  f("early_stopping_patience", p.early_stopping_patience);
  f("margin", p.margin);
  f("mining_random_negatives", p.mining_random_negatives);
  f("mining_nearest", p.mining_nearest);
  f("negatives_per_tuple", p.negatives_per_tuple);
  f("tuples_per_epoch", p.tuples_per_epoch);
  f("student_learning_rate", p.student_learning_rate);
  f("student_epochs", p.student_epochs);
  f("student_batch_size", p.student_batch_size);
}

std::string known_fields() {
  std::string out;
  Preset any;
  for_each_field(any, [&](const char* key, auto&) {
    if (!out.empty()) out += ", ";
    out += key;
  });
  return out;
}

template <typename T>
bool parse_exact(const std::string& text, T& out) {
  std::istringstream in(text);
  T v{};
  in >> v;
  if (in.fail() || !(in >> std::ws).eof()) return false;
  out = v;
  return true;
}

bool parse_exact(const std::string& text, std::string& out) {
  out = text;
  return true;
}

}  // namespace

const std::vector<Preset>& presets() {
  static const std::vector<Preset> all{paper_preset(), cpu_preset(), tiny_preset()};
  return all;
}

Preset preset_by_name(const std::string& name) {
  std::string names;
  for (const Preset& p : presets()) {
    if (p.name == name) return p;
    names += (names.empty() ? "" : ", ") + p.name;
  }
  throw StunError("unknown preset '" + name + "' (expected " + names + ")");
}

nlohmann::ordered_json to_json(const Preset& preset) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for_each_field(preset, [&](const char* key, const auto& value) { j[key] = value; });
  return j;
}

Preset preset_from_json(const nlohmann::json& j, const Preset& base) {
  if (!j.is_object()) throw StunError("preset: expected a JSON object");
  Preset p = base;
  for (const auto& item : j.items()) {
    bool found = false;
    for_each_field(p, [&](const char* key, auto& field) {
      if (item.key() != key) return;
      found = true;
      using T = std::decay_t<decltype(field)>;
      const nlohmann::json& v = item.value();
      const bool ok = std::is_same_v<T, std::string> ? v.is_string()
                      : std::is_integral_v<T>        ? v.is_number_integer()
                                                     : v.is_number();
      if (!ok) throw StunError("preset: '" + item.key() + "' has the wrong type: " + json_text(v));
      field = v.get<T>();
    });
    if (!found)
      throw StunError("preset: unknown field '" + item.key() + "' (known: " + known_fields() + ")");
  }
  return p;
}

void apply_override(Preset& preset, const std::string& field, const std::string& value) {
  Preset p = preset;
  bool found = false;
  for_each_field(p, [&](const char* key, auto& f) {
    if (field != key) return;
    found = true;
    if (!parse_exact(value, f))
      throw StunError("preset field '" + field + "': cannot read '" + value + "'");
  });
  if (!found)
    throw StunError("unknown preset field '" + field + "' (known: " + known_fields() + ")");
  validate(p);
  preset = p;
}

void validate(const Preset& p) {
  auto need = [&](bool ok, const std::string& what) {
    if (!ok) throw StunError("preset '" + p.name + "': " + what);
  };
  backbone_arch_from_string(p.backbone);
  need(p.input_size >= 32 && p.input_size <= 4096, "input_size must be in [32, 4096]");
  need(p.learning_rate > 0 && p.student_learning_rate > 0, "learning rates must be positive");
  need(p.lr_decay > 0 && p.lr_decay <= 1, "lr_decay must be in (0, 1]");
  need(p.weight_decay >= 0, "weight_decay must be >= 0");
  need(p.epochs >= 1 && p.student_epochs >= 1, "epochs must be >= 1");
  need(p.batch_size >= 1 && p.student_batch_size >= 1, "batch sizes must be >= 1");
  need(p.early_stopping_patience >= 1, "early_stopping_patience must be >= 1");
  need(p.tuples_per_epoch >= 0, "tuples_per_epoch must be >= 0 (0: all)");
  need(p.negatives_per_tuple >= 1 && p.mining_nearest >= p.negatives_per_tuple &&
           p.mining_random_negatives >= 1,
       "need mining_random_negatives >= 1 and mining_nearest >= negatives_per_tuple >= 1");
}

Preset preset_with(const std::string& name, const std::vector<std::string>& overrides) {
  Preset p = preset_by_name(name);
  for (const auto& s : overrides) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw StunError("--set expects FIELD=VALUE, got '" + s + "'");
    apply_override(p, s.substr(0, eq), s.substr(eq + 1));
  }
  return p;
}

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const Preset& p : presets()) names.push_back(p.name);
  return names;
}

}  // namespace stun
