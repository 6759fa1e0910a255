#pragma once
// The application's resources (resources/stun.qrc): its icon, its style
// sheet, the About dialog's text; and where the installed user guide is.

#include <QIcon>
#include <QString>
#include <QStringList>

namespace stun::ui {

// Registers the compiled resources (idempotent; the accessors below call it).
void init_resources();
// The icon in every size the resources hold (SVG and 16-256 px PNGs).
QIcon application_icon();
// resources/style/stun.qss.
QString style_sheet();
// resources/text/about.html with the version and the libraries this
// process runs on (Qt, LibTorch, OpenCV, HDF5, matio, Eigen, the BLAS).
QString about_text();
// The user guide's front page (the HTML site built from docs/): installed
// under the prefix's share/doc/stun-studio/html, or in the build tree's
// docs/html; empty when neither exists. `searched` receives the places tried.
QString user_guide(QStringList* searched = nullptr);

}  // namespace stun::ui
