"""YAML parsing that refuses a key given twice in one mapping.

PyYAML (and so a plain ``yaml.safe_load``) silently keeps the last of two
equal keys; in a scenario that hides a typo or a merge gone wrong.
"""

import yaml

_MERGE_TAG = "tag:yaml.org,2002:merge"


class UniqueKeyLoader(yaml.SafeLoader):
    """``SafeLoader`` that raises ``yaml.YAMLError`` on a duplicate mapping key."""


def _construct_unique_mapping(loader: UniqueKeyLoader, node: yaml.MappingNode,
                              deep: bool = False) -> dict:
    first_line: dict[str, int] = {}
    for key_node, _ in node.value:
        if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE_TAG:
            continue  # merged keys may be overridden; construct_mapping checks the rest
        key = key_node.value
        if key in first_line:
            raise yaml.YAMLError(f"line {key_node.start_mark.line + 1}: duplicate key "
                                 f"{key!r} (first given on line {first_line[key]})")
        first_line[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep)


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                _construct_unique_mapping)


def safe_load_unique(text: str) -> object:
    """``yaml.safe_load(text)``, but a duplicate key raises ``yaml.YAMLError``."""
    return yaml.load(text, Loader=UniqueKeyLoader)
