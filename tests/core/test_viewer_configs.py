"""config/rviz/redelta.rviz and config/foxglove/redelta.json: they parse, and what they show
is what the nodes publish (the topics of docs/nodes.md's table, the visualizer's frame)."""

import json
import re

import yaml
from conftest import REPO

CONFIG = REPO / 'config'


def documented_topics():
    """'/delta/<topic>' for every topic row of docs/nodes.md's topic table."""
    text = (REPO / 'docs' / 'nodes.md').read_text()
    table = text[text.index('## Topics'):text.index('## Lockstep and real time')]
    return {name if name.startswith('/') else f'/delta/{name}'
            for name in re.findall(r'^\| `([^`]+)` \|', table, re.M)}


def test_rviz_shows_the_markers_in_the_visualizers_frame():
    rviz = yaml.safe_load((CONFIG / 'rviz' / 'redelta.rviz').read_text())
    manager = rviz['Visualization Manager']
    markers = [d for d in manager['Displays'] if d['Class'].endswith('/MarkerArray')]
    assert [d['Topic']['Value'] for d in markers] == ['/delta/markers']
    assert '/delta/markers' in documented_topics()
    frame = yaml.safe_load((CONFIG / 'nodes' / 'visualizer.yaml').read_text())[
        '/**']['ros__parameters']['frame_id']
    assert manager['Global Options']['Fixed Frame'] == frame


def test_foxglove_shows_topics_the_nodes_publish():
    layout = json.loads((CONFIG / 'foxglove' / 'redelta.json').read_text())
    panels = layout['configById']
    topics = set()
    for config in panels.values():
        topics |= set(config.get('topics', {}))
        topics |= {path['value'].split('.')[0] for path in config.get('paths', [])}
    assert '/delta/markers' in topics
    assert topics <= documented_topics(), topics - documented_topics()

    # every panel named in the layout tree exists
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert set(leaves(layout['layout'])) == set(panels)
