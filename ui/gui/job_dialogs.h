#pragma once
// The dialogs that set up a background job: the embedding options (which
// methods the run file will have, MC Dropout passes, PFE by MLS) and a
// training (what to train: a teacher, a STUN student, MC Dropout, BTL or
// PFE; dataset, the teacher a student or PFE learns from, output, preset,
// loss, epochs, resume, and whether to add the result to the open run).

#include <QDialog>

#include "core/jobs/embed_job.h"
#include "core/jobs/train_job.h"
#include "core/jobs/verify_job.h"

QT_BEGIN_NAMESPACE
class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QSpinBox;
QT_END_NAMESPACE

namespace stun::ui {

class EmbedOptionsDialog : public QDialog {
  Q_OBJECT
 public:
  // Starts from `request`'s options; lists plan_embedding(request)'s methods.
  explicit EmbedOptionsDialog(const EmbedRequest& request, QWidget* parent = nullptr);
  // `request` with the options chosen.
  EmbedRequest request() const;

 private:
  void refresh();

  EmbedRequest request_;
  QLabel* methods_;
  QSpinBox* passes_;
  QCheckBox* mls_;
  QLineEdit* cities_;     // MSLS only
  QCheckBox* panoramas_;  // MSLS only
};

class TrainDialog : public QDialog {
  Q_OBJECT
 public:
  // `run_open`: a run file is open, so the result can be added to it.
  explicit TrainDialog(QWidget* parent = nullptr, bool run_open = false);
  // The request; its data is empty when no dataset folder was given.
  TrainRequest request() const;
  // Embed the best checkpoint into the open run when training ends.
  bool add_to_run() const;

 private:
  void method_changed();

  QComboBox* method_;
  QLineEdit* data_;
  QLineEdit* teacher_;
  QLineEdit* out_;
  QComboBox* preset_;
  QComboBox* loss_;
  QSpinBox* epochs_;
  QCheckBox* resume_;
  QCheckBox* add_;
  QString default_out_;  // the output folder the method filled in
};

// Methods > Verify matches: the settings of `stun verify` (VerifyRequest,
// described once), for one of the open run's stored methods.
class VerifyDialog : public QDialog {
  Q_OBJECT
 public:
  // `methods`: the run's stored methods with the depth K each stores.
  VerifyDialog(const std::vector<std::pair<std::string, int64_t>>& methods,
               QWidget* parent = nullptr);
  VerifyRequest request() const;

 private:
  void method_changed();

  std::vector<std::pair<std::string, int64_t>> methods_;
  QComboBox* method_;
  QSpinBox* k_;
  QComboBox* features_;
  QSpinBox* max_features_;
  QDoubleSpinBox* upscale_;
  QComboBox* model_;
  QDoubleSpinBox* ratio_;
  QDoubleSpinBox* threshold_;
};

}  // namespace stun::ui
