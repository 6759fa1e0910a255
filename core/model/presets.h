#pragma once
// Training presets (docs/method.md "Presets"): every number a training run
// needs, bundled under a name. `paper` is the paper's configuration; `cpu`
// and `tiny` are from-scratch presets for this two-core machine (their own
// learning rates, docs/method.md "Optimisation"), not changes to the
// paper's. Every field can be overridden by name (apply_override) and the
// whole preset is recorded as JSON in a checkpoint's sidecar.
//
// No torch here: this header is safe to include anywhere.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace stun {

struct Preset {
  std::string name;
  std::string backbone;  // "resnet50" | "resnet18" | "small" (backbone_arch_from_string)
  int input_size = 0;    // images are resized to input_size x input_size

  // Optimisation (Adam; teacher and student alike unless stated).
  double learning_rate = 0;
  double lr_decay = 0.99;  // multiplied into the learning rate after every epoch
  double weight_decay = 1e-3;
  int epochs = 0;                   // teacher's maximum number of epochs
  int batch_size = 0;               // teacher: tuples per batch
  int early_stopping_patience = 0;  // epochs without a better validation recall@1

  // Teacher loss margin; <= 0 means the loss's own default (default_margin():
  // contrastive 0.4, triplet and quadruplet 0.1).
  double margin = 0;

  // Tuple mining (docs/method.md "Tuple mining").
  int mining_random_negatives = 1000;  // random potential negatives per query and epoch
  int mining_nearest = 100;            // of those (+ remembered ones), the nearest kept
  int negatives_per_tuple = 10;
  // Tuples trained per epoch, a random subset of the mined ones (0: all, as
  // the released code). The CPU presets use it to keep epochs short.
  int tuples_per_epoch = 0;

  // Student.
  double student_learning_rate = 0;
  int student_epochs = 0;
  int student_batch_size = 0;  // images per batch
};

// The presets, in the order a user sees them: paper, cpu, tiny.
const std::vector<Preset>& presets();
// The presets' names, in presets() order.
std::vector<std::string> preset_names();
// The preset called `name`; throws StunError naming the known presets.
Preset preset_by_name(const std::string& name);

// Every field, in declaration order, keyed by its name.
nlohmann::ordered_json to_json(const Preset& preset);
// Inverse of to_json. Missing keys keep `base`'s values; an unknown key or a
// value of the wrong type throws StunError naming the key.
Preset preset_from_json(const nlohmann::json& j, const Preset& base = {});

// Sets one field from its text form, as a command-line flag gives it
// ("learning_rate", "3e-4"). Throws StunError for an unknown field or a value
// that does not parse as the field's type, or a value out of range.
void apply_override(Preset& preset, const std::string& field, const std::string& value);

// The preset called `name` with every "FIELD=VALUE" of `overrides` applied
// in order (--set); throws StunError naming a malformed one.
Preset preset_with(const std::string& name, const std::vector<std::string>& overrides);

// Throws StunError if a value is out of range (non-positive size, rate, ...).
void validate(const Preset& preset);

}  // namespace stun
