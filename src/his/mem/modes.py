"""Names and indices of the seven body-wheel motion-modes and the energy classes.

The indices are the order of thesis Table 3.3 and equal the constants of
``his_msgs/ModeEnergy``.
"""

from his.errors import ParameterError

#: Motion-mode names, index = ModeEnergy constant (Table 3.3 order).
MODE_NAMES = ('body_roll', 'body_pitch', 'body_bounce',
              'wheel_bounce', 'wheel_roll', 'wheel_pitch', 'articulation')
NUM_MODES = len(MODE_NAMES)
NO_DOMINANT_MODE = 255

#: (group, pattern) of each mode: the group is 'body' or 'wheel'; the pattern is the
#: corner motion that characterises the mode shape.
MODE_KIND = {
    'body_roll': ('body', 'roll'), 'body_pitch': ('body', 'pitch'),
    'body_bounce': ('body', 'bounce'), 'wheel_bounce': ('wheel', 'bounce'),
    'wheel_roll': ('wheel', 'roll'), 'wheel_pitch': ('wheel', 'pitch'),
    'articulation': ('wheel', 'articulation'),
}

# Energy classes of thesis Table 3.1.
VIBRATION, VIB_MOTION, EXT_MOTION = 0, 1, 2
ENERGY_CLASS_NAMES = ('vibration', 'vib_motion', 'ext_motion')


def mode_index(name):
    """Index of a mode name (``'body_roll'`` -> 0)."""
    try:
        return MODE_NAMES.index(name)
    except ValueError:
        raise ParameterError(
            f'unknown motion-mode {name!r}; expected one of {MODE_NAMES}') from None


def mode_of(group, pattern):
    """Mode name of a (group, pattern) pair."""
    for name, kind in MODE_KIND.items():
        if kind == (group, pattern):
            return name
    raise ParameterError(f'no motion-mode is a {group} {pattern}')
