"""Code statistics of the package: lines, the longest functions, function-level imports.

Usage: ``python tools/code_stats.py [--limit 60] [src/iadsim]``.  Prints the package's line
count, every function longer than ``--limit`` lines (longest first; with its length less
its docstring, "code") and every import statement inside a function body.
"""

import argparse
import ast
from pathlib import Path


def functions(tree: ast.AST):
    """(qualified name, node) of every function and method in ``tree``."""
    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                yield name, child
                yield from walk(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.")
            else:
                yield from walk(child, prefix)
    yield from walk(tree, "")


def docstring_lines(node) -> int:
    """Lines of the docstring of function ``node`` (0 without one)."""
    first = node.body[0] if node.body else None
    if isinstance(first, ast.Expr) and isinstance(getattr(first, "value", None), ast.Constant) \
            and isinstance(first.value.value, str):
        return first.end_lineno - first.lineno + 1
    return 0


def local_imports(node: ast.AST):
    """Import statements inside the body of function ``node`` (not in nested functions'
    own count: those are listed under the nested function)."""
    for child in ast.walk(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", default="src/iadsim")
    parser.add_argument("--limit", type=int, default=60)
    args = parser.parse_args()
    files = sorted(Path(args.root).rglob("*.py"))
    total = sum(len(path.read_text().splitlines()) for path in files)
    long, imports = [], set()
    for path in files:
        tree = ast.parse(path.read_text())
        for name, node in functions(tree):
            length = node.end_lineno - node.lineno + 1
            if length > args.limit:
                code = length - docstring_lines(node)
                long.append((length, f"(code {code:3d})  {path}:{node.lineno} {name}"))
            for statement in local_imports(node):
                imports.add((str(path), statement.lineno, ast.unparse(statement)))
    print(f"{len(files)} files, {total} lines")
    print(f"functions over {args.limit} lines: {len(long)}")
    for length, where in sorted(long, reverse=True):
        print(f"  {length:4d}  {where}")
    print(f"function-level imports: {len(imports)}")
    for path, line, text in sorted(imports):
        print(f"  {path}:{line}  {text}")


if __name__ == "__main__":
    main()
