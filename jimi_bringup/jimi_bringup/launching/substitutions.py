"""``$(...)`` substitutions of the ROS 2 launch frontend (launch, launch_ros), evaluated here.

Grammar (launch's grammar.lark): a value is literal text with embedded ``$(name arg ...)``
calls; arguments are separated by spaces, may be quoted (``'a b'`` or ``"a b"``, in which
substitutions are still evaluated) and may themselves be substitutions
(``$(equals $(var source) sim)``).

Substitutions (the names and arities of ROS 2 Jazzy):

- ``$(var NAME)``: a launch configuration (an ``arg`` or a ``let``).
- ``$(env NAME [DEFAULT])``: an environment variable (error when unset and no default).
- ``$(find-pkg-share PKG)``: the share directory of package PKG (``install/PKG/share/PKG``).
- ``$(exec-in-pkg EXECUTABLE PKG)``: the path of a package's executable.
- ``$(dirname)``, ``$(filename)``: the directory / path of the launch file being read.
- ``$(equals A B)``, ``$(not-equals A B)``: ``true``/``false``.
- ``$(not X)``, ``$(and X Y)``, ``$(or X Y)``, ``$(all X ...)``, ``$(any X ...)``: boolean logic.
- ``$(if COND THEN [ELSE])``: THEN when COND is true, else ELSE (default ``''``).
- ``$(eval EXPRESSION [MODULES])``: a Python expression with ``math`` and the comma-separated
  MODULES importable (``$(eval "time.strftime('%Y%m%d-%H%M%S')" time)``).
"""

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import importlib
import math
import os
from pathlib import Path
from typing import Any

from jimi_bringup.launching.errors import SubstitutionError
from jimi_bringup.launching.packages import find_executable, find_package_share

_TRUE = frozenset({'true', '1', 'yes', 'on'})
_FALSE = frozenset({'false', '0', 'no', 'off', ''})
QUOTES = ("'", '"')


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


def _fn_var(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(var NAME) takes one argument, got {args!r}')
    name = args[0]
    if name not in ctx.arguments:
        known = ', '.join(sorted(ctx.arguments)) or '(none)'
        raise SubstitutionError(
            f'{where}: $(var {name}): no launch configuration {name!r} '
            f'(an arg or a let; known: {known})'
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


def _fn_filename(ctx: Context, args: list[str], where: str) -> str:
    if args:
        raise SubstitutionError(f'{where}: $(filename) takes no argument')
    if ctx.current_file is None:
        raise SubstitutionError(f'{where}: $(filename) used outside a description file')
    return str(ctx.current_file)


def _fn_equals(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(equals A B) takes two arguments, got {args!r}')
    return _bool_str(_comparable(args[0]) == _comparable(args[1]))


def _fn_not_equals(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(not-equals A B) takes two arguments, got {args!r}')
    return _bool_str(_comparable(args[0]) != _comparable(args[1]))


def _comparable(value: str) -> str:
    """Booleans compare by value, as launch's EqualsSubstitution does (True == true)."""
    lowered = value.strip().lower()
    return lowered if lowered in ('true', 'false') else value


def _fn_not(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 1:
        raise SubstitutionError(f'{where}: $(not X) takes one argument')
    return _bool_str(not parse_bool(args[0], f'{where}: $(not)'))


def _fn_and(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(and X Y) takes two arguments ($(all ...) for more)')
    return _bool_str(all(parse_bool(a, f'{where}: $(and)') for a in args))


def _fn_or(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(or X Y) takes two arguments ($(any ...) for more)')
    return _bool_str(any(parse_bool(a, f'{where}: $(or)') for a in args))


def _fn_all(ctx: Context, args: list[str], where: str) -> str:
    if not args:
        raise SubstitutionError(f'{where}: $(all X ...) needs arguments')
    return _bool_str(all(parse_bool(a, f'{where}: $(all)') for a in args))


def _fn_any(ctx: Context, args: list[str], where: str) -> str:
    if not args:
        raise SubstitutionError(f'{where}: $(any X ...) needs arguments')
    return _bool_str(any(parse_bool(a, f'{where}: $(any)') for a in args))


def _fn_if(ctx: Context, args: list[str], where: str) -> str:
    if len(args) not in (2, 3):
        raise SubstitutionError(f'{where}: $(if COND THEN [ELSE]) takes 2 or 3 arguments')
    chosen = parse_bool(args[0], f'{where}: $(if)')
    return args[1] if chosen else (args[2] if len(args) == 3 else '')


def _fn_eval(ctx: Context, args: list[str], where: str) -> str:
    """A Python expression, with the names of `math` and the comma-separated MODULES."""
    if len(args) not in (1, 2):
        raise SubstitutionError(f'{where}: $(eval EXPRESSION [MODULES]) takes 1 or 2 arguments')
    names: dict[str, Any] = dict(vars(math))
    for module_name in (m.strip() for m in (args[1] if len(args) == 2 else 'math').split(',')):
        try:
            names[module_name] = importlib.import_module(module_name)
        except ImportError:
            raise SubstitutionError(f'{where}: $(eval): no module {module_name!r}') from None
    try:
        return str(eval(args[0], {}, names))  # launch files are trusted code, as in ROS
    except Exception as exc:  # noqa: BLE001 (any error of the expression is the file's)
        raise SubstitutionError(f'{where}: $(eval {args[0]!r}): {exc!r}') from None


def _fn_exec_in_pkg(ctx: Context, args: list[str], where: str) -> str:
    if len(args) != 2:
        raise SubstitutionError(f'{where}: $(exec-in-pkg EXECUTABLE PKG) takes two arguments')
    path = find_executable(args[1], args[0], ctx.environ)
    if path is None:
        raise SubstitutionError(
            f'{where}: $(exec-in-pkg {args[0]} {args[1]}): no such executable in the package'
        )
    return str(path)


FUNCTIONS: dict[str, Callable[[Context, list[str], str], str]] = {
    'var': _fn_var,
    'env': _fn_env,
    'find-pkg-share': _fn_find_pkg_share,
    'exec-in-pkg': _fn_exec_in_pkg,
    'dirname': _fn_dirname,
    'filename': _fn_filename,
    'equals': _fn_equals,
    'not-equals': _fn_not_equals,
    'not': _fn_not,
    'and': _fn_and,
    'or': _fn_or,
    'all': _fn_all,
    'any': _fn_any,
    'if': _fn_if,
    'eval': _fn_eval,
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
            if self.peek('$('):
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
        """One argument: unquoted up to a space or ')', or quoted ('...' / "...") whole."""
        if self.text[self.pos] in QUOTES:
            return self.parse_quoted(self.text[self.pos])
        out: list[str] = []
        while self.pos < len(self.text):
            c = self.text[self.pos]
            if c.isspace() or c == ')':
                break
            if self.peek('$('):
                out.append(self.parse_call())
            else:
                out.append(c)
                self.pos += 1
        return ''.join(out)

    def parse_quoted(self, quote: str) -> str:
        """A quoted argument: spaces and parentheses are text; substitutions are evaluated."""
        start = self.pos
        self.pos += 1
        out: list[str] = []
        while self.pos < len(self.text):
            if self.peek(quote):
                self.pos += 1
                return ''.join(out)
            if self.peek('\\' + quote):
                out.append(quote)
                self.pos += 2
            elif self.peek('$('):
                out.append(self.parse_call())
            else:
                out.append(self.text[self.pos])
                self.pos += 1
        self.pos = start
        raise self.error('unterminated quote')


def has_substitution(text: str) -> bool:
    """True when ``text`` contains a ``$(...)`` call."""
    return '$(' in text


def substitute(text: str, ctx: Context, where: str) -> str:
    """Evaluate every substitution in ``text``; ``where`` locates it in error messages."""
    return _Parser(text, ctx, where).parse_text()
