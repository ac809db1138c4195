"""The sign-in form and, once signed in, who is signed in and a sign-out button.

When the dispatcher has an OpenID Connect provider, a link "Sign in with <provider>"
under the form opens the provider's sign-in in a new tab (``web.handoff`` registers the
tab's one-time handoff and claims the session once the person signed in there).

The form is a viser form, so Enter in either field signs in as the button does.
viser's text input has no password type; the password field is masked with CSS
(``-webkit-text-security``, which Chromium, Safari and current Firefox honour), and
its value is cleared after every attempt so it never lingers in the page or in the
server's copy of the GUI state.

viser 1.1.1's client throttles a panel's GUI messages to one per 50 ms and keeps only
the latest of a burst, so an Enter pressed within 50 ms of the last keystroke (a
password manager that fills and submits, a badge reader typing a suffix) reaches the
dispatcher without the field's last update: the form then answers "enter your username
and password" and clears the password, and a second attempt goes through.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from html import escape

import viser

from web.models import SignedIn
from web.tables import BLOCK_STYLE

# Why a sign-in failed (shown in red under the form), or None once signed in.
SignIn = Callable[[str, str], str | None]


def password_mask_css(label_for: str) -> str:
    """CSS that draws the input labelled ``label_for`` as dots. viser lays a labelled
    input out as ``<div><div><p><label for=uuid>`` beside ``<div><input>``."""
    row = f'div:has(> div > p > label[for="{label_for}"])'
    return f"<style>{row} input {{-webkit-text-security: disc; text-security: disc;}}</style>"


def error_html(message: str) -> str:
    if not message:
        return ""
    return f"<div style='{BLOCK_STYLE};color:#c62828' role='alert'>{escape(message)}</div>"


def provider_link_html(provider_name: str, login_url: str) -> str:
    """The OpenID Connect sign-in: a new browser tab (viser cannot navigate this one)."""
    return (
        f"<div style='{BLOCK_STYLE}'><a href='{escape(login_url, quote=True)}' "
        f"target='_blank' rel='noopener noreferrer'>Sign in with {escape(provider_name)}</a>"
        "<br><span style='color:#666'>opens a new tab; this one signs in once you have</span>"
        "</div>"
    )


def signed_in_html(who: SignedIn) -> str:
    return (
        f"<div style='{BLOCK_STYLE}'>Signed in as <b>{escape(who.username)}</b> "
        f"<span style='color:#666'>({escape(who.role)})</span></div>"
    )


class SignInPanel:
    """Built inside the caller's current GUI container; ``sign_in`` is called on a
    viser worker thread and returns the reason it failed, or None."""

    def __init__(self, gui: viser.GuiApi, *, sign_in: SignIn, sign_out: Callable[[], None]) -> None:
        self._sign_in = sign_in
        self._busy = threading.Lock()
        self.form = gui.add_form("Sign in")
        with self.form:
            self.username = gui.add_text("Username", "")
            self.password = gui.add_text("Password", "")
            self.sign_in_button = gui.add_button("Sign in", icon=viser.Icon.LOGIN)
            self.error = gui.add_html("")
        # the form's own label: viser keeps the uuid private, the CSS needs it
        self.mask = gui.add_html(password_mask_css(self.password._impl.uuid))
        self.provider = gui.add_html("", visible=False)  # the OpenID Connect link, if any
        self.who = gui.add_html("", visible=False)
        self.sign_out_button = gui.add_button("Sign out", icon=viser.Icon.LOGOUT, visible=False)
        self.sign_in_button.on_click(self._on_attempt)
        self.form.on_submit(self._on_attempt)  # Enter in either field
        self.sign_out_button.on_click(lambda _event: sign_out())

    def _on_attempt(self, _event: object) -> None:
        self.attempt()

    def attempt(self) -> str | None:
        """Sign in with the form's fields; returns (and shows) why not, or None. A
        second click while one attempt is out is ignored."""
        if not self._busy.acquire(blocking=False):
            return None
        try:
            username, password = self.username.value.strip(), self.password.value
            self.password.value = ""  # type: ignore[misc]  # viser's setter
            if not username or not password:
                reason: str | None = "enter your username and password"
            else:
                self.sign_in_button.disabled = True
                try:
                    reason = self._sign_in(username, password)
                finally:
                    self.sign_in_button.disabled = False
            self.error.content = error_html(reason or "")
            return reason
        finally:
            self._busy.release()

    def show_provider_link(self, provider_name: str, login_url: str) -> None:
        self.provider.content = provider_link_html(provider_name, login_url)
        self.provider.visible = True

    def show_signed_in(self, who: SignedIn) -> None:
        self.form.visible = False
        self.provider.visible = False
        self.provider.content = ""  # a spent link
        self.username.value = ""  # type: ignore[misc]  # the next person at a shared desk
        self.error.content = ""
        self.who.content = signed_in_html(who)
        self.who.visible = True
        self.sign_out_button.visible = True

    def show_signed_out(self, message: str = "") -> None:
        """The form again; ``message`` says why the last session ended."""
        self.who.visible = False
        self.sign_out_button.visible = False
        self.password.value = ""  # type: ignore[misc]  # viser's setter
        self.form.visible = True
        self.error.content = (
            f"<div style='{BLOCK_STYLE};color:#666'>{escape(message)}</div>" if message else ""
        )
