"""Usage errors that help: misspellings named with the nearest valid option or command, and --json=OUT told
apart from a bare --json (which argparse cannot do by itself)."""
from __future__ import annotations

import argparse
import sys

from ..runtime.params import InputError

JSON_FILE = "--json-file"  # what main() turns --json=OUT into, so that a bare --json stays a flag


def split_json_eq(argv):
    """--json=OUT -> --json-file OUT (argparse cannot tell --json=OUT from --json OUT by itself)."""
    out = []
    for tok in argv:
        if tok == "--":
            out.append(tok)
            out.extend(argv[len(out):])
            break
        if tok.startswith("--json="):
            value = tok[len("--json="):]
            if not value:
                raise InputError("--json=OUT needs a file name (or give a bare --json for stdout)")
            out += [JSON_FILE, value]
        else:
            out.append(tok)
    return out


class Parser(argparse.ArgumentParser):
    """Usage errors as one `error:` line, exit status 2, naming the option meant when one is misspelled."""

    def parse_known_args(self, args=None, namespace=None):
        self._seen = list(sys.argv[1:] if args is None else args)  # for error(): which words were given
        return super().parse_known_args(args, namespace)

    def _unknown_options(self):
        """(unknown --words given, the options they could have meant): of the subcommand when one was given
        (argparse reports a subcommand's unrecognized words from the top-level parser)."""
        parser, seen = self, getattr(self, "_seen", [])
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                words = [i for i, tok in enumerate(seen) if not tok.startswith("-")]
                if words and seen[words[0]] in action.choices:
                    parser, seen = action.choices[seen[words[0]]], seen[words[0] + 1:]
                else:  # no (valid) subcommand: only the words before it are the top level's
                    seen = seen[:words[0]] if words else seen
        known = set(parser._option_string_actions)
        words = []
        for tok in seen:
            if tok == "--":
                break
            name = tok.split("=", 1)[0]
            if name.startswith("--") and len(name) > 2 and name not in known and name != JSON_FILE \
                    and not any(k.startswith(name) for k in known):  # argparse accepts unique prefixes
                words.append(name)
        return words, sorted(o for o in known if o.startswith("--") and o != JSON_FILE), parser.prog

    def error(self, message):
        import difflib

        hints = []
        words, options, prog = self._unknown_options()
        for word in words:
            if word == "--debug":  # a global option given after the command
                hints.append("--debug goes before the command: impactdamper --debug COMMAND ...")
                continue
            near = difflib.get_close_matches(word, options, n=1, cutoff=0.5)
            hints.append(f"unknown option {word}" + (f" (did you mean {near[0]}?)" if near else ""))
        if "invalid choice" in message:
            choices = [c for a in self._actions if a.choices for c in a.choices]
            bad = message.split("invalid choice: ", 1)[1].split("'")[1] if "'" in message else ""
            near = difflib.get_close_matches(bad, [str(c) for c in choices], n=1, cutoff=0.6)
            if near:
                message += f"; did you mean {near[0]!r}?"
        if hints:  # a misspelled option is the cause of 'required' and 'unrecognized' errors alike
            message = "; ".join(hints) + f" (see `{prog} --help`)"
        elif "unrecognized arguments" in message and any(t == "--json" for t in getattr(self, "_seen", [])):
            message += " (to write JSON to a file, give --json=OUT)"
        self.exit(2, f"error: {self.prog}: {message}\n")
