#pragma once
// The dialogs that set up a background job: the embedding options (which
// methods the run file will have, MC Dropout passes, PFE by MLS) and a
// teacher's training (dataset, output, preset, loss, epochs).

#include <QDialog>

#include "core/jobs/embed_job.h"
#include "core/jobs/train_job.h"

QT_BEGIN_NAMESPACE
class QCheckBox;
class QComboBox;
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
  explicit TrainDialog(QWidget* parent = nullptr);
  // The request; its data is empty when no dataset folder was given.
  TrainRequest request() const;

 private:
  QLineEdit* data_;
  QLineEdit* out_;
  QComboBox* preset_;
  QComboBox* loss_;
  QSpinBox* epochs_;
};

}  // namespace stun::ui
