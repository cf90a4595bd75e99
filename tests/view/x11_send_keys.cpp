// Test helper: presses keys and drags the mouse in a window of the X display, found by its
// title, with XSendEvent (so the viewer's shortcuts and camera can be driven under xvfb-run).
// Usage: x11_send_keys TITLE [ACTION...]; an action is a keysym (F5, space, p) or
// drag:X0,Y0,X1,Y1 (left button, window pixels: focuses the window and moves the pointer);
// none: only look for the window.
// Exit 0 sent, 1 window not found,
// 2 usage or no display. Each key is held for 0.7 s: Dear ImGui 1.86 samples key states once a
// frame, so a press released within the same frame would go unseen.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

namespace {

Window find_window(Display* display, Window root, const char* title) {
    char* name = nullptr;
    if (XFetchName(display, root, &name) && name) {
        const bool match = std::strcmp(name, title) == 0;
        XFree(name);
        if (match) return root;
    }
    Window parent, *children = nullptr;
    unsigned count = 0;
    Window found = 0;
    if (XQueryTree(display, root, &root, &parent, &children, &count)) {
        for (unsigned i = 0; i < count && !found; ++i) found = find_window(display, children[i], title);
        if (children) XFree(children);
    }
    return found;
}

// The fields motion and button events share.
template <class Event>
Event pointer_event(Display* display, Window window, int type, int x, int y) {
    Event e{};
    e.type = type, e.display = display, e.window = window;
    e.x = x, e.y = y, e.same_screen = True;
    return e;
}

} // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s TITLE [KEYSYM...]\n", argv[0]);
        return 2;
    }
    Display* display = XOpenDisplay(nullptr);
    if (!display) {
        std::fprintf(stderr, "x11_send_keys: cannot open the display\n");
        return 2;
    }
    const Window window = find_window(display, DefaultRootWindow(display), argv[1]);
    if (!window) {
        std::fprintf(stderr, "x11_send_keys: no window titled '%s'\n", argv[1]);
        XCloseDisplay(display);
        return 1;
    }
    const auto hold = [] { std::this_thread::sleep_for(std::chrono::milliseconds(700)); };
    for (int a = 2; a < argc; ++a) {
        int x0, y0, x1, y1;
        if (std::sscanf(argv[a], "drag:%d,%d,%d,%d", &x0, &y0, &x1, &y1) == 4) {
            XEvent e{};
            auto send = [&](int type, long mask, int x, int y) {
                if (type == MotionNotify) {
                    e.xmotion = pointer_event<XMotionEvent>(display, window, type, x, y);
                    e.xmotion.state = Button1Mask;
                } else {
                    e.xbutton = pointer_event<XButtonEvent>(display, window, type, x, y);
                    e.xbutton.button = Button1;
                }
                // GLFW reads the pointer position from the server: move the real pointer too.
                if (type == MotionNotify) XWarpPointer(display, None, window, 0, 0, 0, 0, x, y);
                XSendEvent(display, window, True, mask, &e);
                XFlush(display);
                hold();
            };
            // Dear ImGui 1.86 reads the pointer only while the window has the input focus.
            XSetInputFocus(display, window, RevertToParent, CurrentTime);
            send(MotionNotify, PointerMotionMask, x0, y0);
            send(ButtonPress, ButtonPressMask, x0, y0);
            for (int k = 1; k <= 4; ++k)
                send(MotionNotify, PointerMotionMask, x0 + (x1 - x0) * k / 4, y0 + (y1 - y0) * k / 4);
            send(ButtonRelease, ButtonReleaseMask, x1, y1);
            continue;
        }
        const KeySym sym = XStringToKeysym(argv[a]);
        if (sym == NoSymbol) {
            std::fprintf(stderr, "x11_send_keys: unknown key '%s'\n", argv[a]);
            XCloseDisplay(display);
            return 2;
        }
        XKeyEvent key{};
        key.display = display;
        key.window = window;
        key.root = DefaultRootWindow(display);
        key.same_screen = True;
        key.keycode = XKeysymToKeycode(display, sym);
        key.time = CurrentTime;
        const int types[2] = {KeyPress, KeyRelease};
        for (int type : types) {
            key.type = type;
            XSendEvent(display, window, True, type == KeyPress ? KeyPressMask : KeyReleaseMask,
                       reinterpret_cast<XEvent*>(&key));
            XFlush(display);
            hold();
        }
    }
    XCloseDisplay(display);
    return 0;
}
