#pragma once
// The application's resources (resources/stun.qrc): its icon, its style
// sheet and the About dialog's text.

#include <QIcon>
#include <QString>

namespace stun::ui {

// Registers the compiled resources (idempotent; the accessors below call it).
void init_resources();
// The icon in every size the resources hold (SVG and 16-256 px PNGs).
QIcon application_icon();
// resources/style/stun.qss.
QString style_sheet();
// resources/text/about.html with the version filled in.
QString about_text();

}  // namespace stun::ui
