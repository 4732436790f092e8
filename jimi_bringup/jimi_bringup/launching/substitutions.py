"""``$(...)`` substitutions in launch descriptions (a subset of the ROS 2 launch frontend's).

Grammar: a value is literal text with embedded ``$(function arg ...)`` calls; arguments are
separated by whitespace, may be quoted with single quotes (``'a b'``) and may themselves contain
substitutions (``$(eq $(var source) sim)``). ``$$`` is a literal ``$``.

Functions:

- ``$(var NAME)``: the value of launch argument NAME.
- ``$(env NAME [DEFAULT])``: an environment variable (error when unset and no default).
- ``$(find-pkg-share PKG)``: the share directory of package PKG (``install/PKG/share/PKG``).
- ``$(dirname)``: the directory of the description file being read.
- ``$(eq A B)``, ``$(ne A B)``: ``true``/``false`` string comparison.
- ``$(not X)``, ``$(and X Y ...)``, ``$(or X Y ...)``: boolean logic on ``true``/``false``.
- ``$(in X A B ...)``: ``true`` when X equals one of A, B, ...
- ``$(select COND THEN [ELSE])``: THEN when COND is true, else ELSE (default ``''``).
- ``$(file PATH)``: PATH made absolute (from the working directory); an error when it does
  not exist; ``''`` stays ``''`` (no file).
- ``$(now [FORMAT])``: the local time of resolution, ``strftime`` FORMAT (``%Y%m%d-%H%M%S``).
"""

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
import os
from pathlib import Path

from jimi_bringup.launching.errors import SubstitutionError
from jimi_bringup.launching.packages import find_package_share

_TRUE = frozenset({'true', '1', 'yes', 'on'})
_FALSE = frozenset({'false', '0', 'no', 'off', ''})


def parse_bool(value: str, what: str) -> bool:
    """Interpret a resolved string as a boolean; ``what`` names the value in the error."""
    lowered = value.strip().lower()
    if lowered in _TRUE:
        return True
    if lowered in _FALSE:
        return False
    raise SubstitutionError(
        f'{what}: {value!r} is not a boolean (allowed: true/false, 1/0, yes/no, on/off)'
    ) from None


def _bool_str(value: bool) -> str:
    return 'true' if value else 'false'


@dataclass
class Context:
    """What substitutions can see: argument values, the current file, the environment."""

    arguments: Mapping[str, str]
    current_file: Path | None = None
    environ: Mapping[str, str] = field(default_factory=lambda: dict(os.environ))
    now: datetime = field(default_factory=datetime.now)


def _fn_var(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(var NAME) takes one argument, got {args!r}')
    name = args[0]
    if name not in ctx.arguments:
        known = ', '.join(sorted(ctx.arguments)) or '(none)'
        raise SubstitutionError(
            f'{where}: $(var {name}): no launch argument {name!r} (declared: {known})'
        )
    return ctx.arguments[name]


def _fn_env(ctx: Context, args: list[str], where: str) -> str:
    if len(args) not in (1, 2):
        raise SubstitutionError(f'{where}: $(env NAME [DEFAULT]) takes 1 or 2 arguments')
    if args[0] in ctx.environ:
        return ctx.environ[args[0]]
    if len(args) == 2:
        return args[1]
    raise SubstitutionError(f'{where}: $(env {args[0]}): environment variable is not set')


def _fn_find_pkg_share(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(find-pkg-share PKG) takes one argument')
    share = find_package_share(args[0], ctx.environ)
    if share is None:
        raise SubstitutionError(
            f'{where}: $(find-pkg-share {args[0]}): package not found on AMENT_PREFIX_PATH '
            'nor in the workspace (did you `source env.sh`?)'
        )
    return str(share)


def _fn_dirname(ctx: Context, args: list[str], where: str) -> str:
    if args:
        raise SubstitutionError(f'{where}: $(dirname) takes no argument')
    if ctx.current_file is None:
        raise SubstitutionError(f'{where}: $(dirname) used outside a description file')
    return str(ctx.current_file.parent)


def _fn_eq(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(eq A B) takes two arguments, got {args!r}')
    return _bool_str(args[0] == args[1])


def _fn_ne(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(ne A B) takes two arguments, got {args!r}')
    return _bool_str(args[0] != args[1])


def _fn_not(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(not X) takes one argument')
    return _bool_str(not parse_bool(args[0], f'{where}: $(not)'))


def _fn_and(ctx: Context, args: list[str], where: str) -> str:
    if not args:
        raise SubstitutionError(f'{where}: $(and X ...) needs arguments')
    return _bool_str(all(parse_bool(a, f'{where}: $(and)') for a in args))


def _fn_or(ctx: Context, args: list[str], where: str) -> str:
    if not args:
        raise SubstitutionError(f'{where}: $(or X ...) needs arguments')
    return _bool_str(any(parse_bool(a, f'{where}: $(or)') for a in args))


def _fn_in(ctx: Context, args: list[str], where: str) -> str:
    if len(args) < 2:
        raise SubstitutionError(f'{where}: $(in X A ...) needs at least two arguments')
    return _bool_str(args[0] in args[1:])


def _fn_select(ctx: Context, args: list[str], where: str) -> str:
    if len(args) not in (2, 3):
        raise SubstitutionError(f'{where}: $(select COND THEN [ELSE]) takes 2 or 3 arguments')
    chosen = parse_bool(args[0], f'{where}: $(select)')
    return args[1] if chosen else (args[2] if len(args) == 3 else '')


def _fn_file(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(file PATH) takes one argument, got {args!r}')
    if not args[0]:
        return ''
    path = Path(os.path.expanduser(args[0])).resolve()
    if not path.is_file():
        raise SubstitutionError(f'{where}: file {args[0]!r} does not exist ({path})')
    return str(path)


def _fn_now(ctx: Context, args: list[str], where: str) -> str:
    if len(args) > 1:
        raise SubstitutionError(f'{where}: $(now [FORMAT]) takes at most one argument')
    return ctx.now.strftime(args[0] if args else '%Y%m%d-%H%M%S')


FUNCTIONS: dict[str, Callable[[Context, list[str], str], str]] = {
    'var': _fn_var,
    'env': _fn_env,
    'find-pkg-share': _fn_find_pkg_share,
    'dirname': _fn_dirname,
    'eq': _fn_eq,
    'ne': _fn_ne,
    'not': _fn_not,
    'and': _fn_and,
    'or': _fn_or,
    'in': _fn_in,
    'select': _fn_select,
    'now': _fn_now,
    'file': _fn_file,
}


class _Parser:
    """Recursive-descent evaluator over one string (evaluates while parsing)."""

    def __init__(self, text: str, ctx: Context, where: str) -> None:
        self.text = text
        self.pos = 0
        self.ctx = ctx
        self.where = where

    def error(self, message: str) -> SubstitutionError:
        return SubstitutionError(f'{self.where}: {message} in {self.text!r} (column {self.pos})')

    def peek(self, s: str) -> bool:
        return self.text.startswith(s, self.pos)

    def parse_text(self) -> str:
        """Top level: literal text and substitutions up to the end of the string."""
        out: list[str] = []
        while self.pos < len(self.text):
            if self.peek('$$'):
                out.append('$')
                self.pos += 2
            elif self.peek('$('):
                out.append(self.parse_call())
            else:
                out.append(self.text[self.pos])
                self.pos += 1
        return ''.join(out)

    def parse_call(self) -> str:
        start = self.pos
        self.pos += 2  # '$('
        name_start = self.pos
        while self.pos < len(self.text) and not self.text[self.pos].isspace():
            if self.text[self.pos] == ')':
                break
            self.pos += 1
        name = self.text[name_start : self.pos]
        if name not in FUNCTIONS:
            self.pos = start
            raise self.error(
                f'unknown substitution $({name} ...) (known: {", ".join(sorted(FUNCTIONS))})'
            )
        args: list[str] = []
        while True:
            while self.pos < len(self.text) and self.text[self.pos].isspace():
                self.pos += 1
            if self.pos >= len(self.text):
                self.pos = start
                raise self.error(f'unterminated $({name} ...)')
            if self.text[self.pos] == ')':
                self.pos += 1
                break
            args.append(self.parse_arg())
        return FUNCTIONS[name](self.ctx, args, self.where)

    def parse_arg(self) -> str:
        out: list[str] = []
        while self.pos < len(self.text):
            c = self.text[self.pos]
            if c.isspace() or c == ')':
                break
            if self.peek('$$'):
                out.append('$')
                self.pos += 2
            elif self.peek('$('):
                out.append(self.parse_call())
            elif c == "'":
                end = self.text.find("'", self.pos + 1)
                if end < 0:
                    raise self.error('unterminated quote')
                out.append(self.text[self.pos + 1 : end])
                self.pos = end + 1
            else:
                out.append(c)
                self.pos += 1
        return ''.join(out)


def has_substitution(text: str) -> bool:
    """True when ``text`` contains a ``$(...)`` call (``$$`` escapes do not count)."""
    return '$(' in text.replace('$$', '')


def substitute(text: str, ctx: Context, where: str) -> str:
    """Evaluate every substitution in ``text``; ``where`` locates it in error messages."""
    return _Parser(text, ctx, where).parse_text()
