"""Game events: connections, disconnections, pauses and resumptions of each game.

Revision ID: 9daecb94d625
Revises: 25e9b1c448b0
Create Date: 2026-12-14 01:14:23.767112
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '9daecb94d625'
down_revision: str | None = '25e9b1c448b0'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table('game_event',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('game_id', sa.Integer(), nullable=False),
    sa.Column('t', sa.Integer(), nullable=False),
    sa.Column('kind', sa.String(length=16), nullable=False),
    sa.Column('seat', sa.Integer(), nullable=True),
    sa.Column('detail', sa.String(length=256), nullable=False),
    sa.Column('at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['game_id'], ['game.id'], name=op.f('fk_game_event_game_id_game'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_game_event'))
    )
    with op.batch_alter_table('game_event', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_game_event_game_id'), ['game_id'], unique=False)



def downgrade() -> None:
    with op.batch_alter_table('game_event', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_game_event_game_id'))

    op.drop_table('game_event')
