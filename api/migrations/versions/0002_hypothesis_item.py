"""The list item of each hypothesis stored as JSON text (the hot read serves it as is).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-17 14:20:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    from afford.api.storage.repo import hypothesis_item

    with op.batch_alter_table("hypotheses") as batch:
        batch.add_column(sa.Column("item", sa.Text(), server_default="", nullable=False))
    conn = op.get_bind()
    hyp = sa.table(
        "hypotheses",
        *(
            sa.column(c)
            for c in (
                "id",
                "key",
                "scene_id",
                "affordance",
                "class",
                "primitive",
                "shape",
                "confidence",
                "prior",
                "state",
                "rule",
                "n_evidence",
                "version",
            )
        ),
        sa.column("validation", sa.JSON()),
        sa.column("updated_at", sa.DateTime(timezone=True)),
        sa.column("item", sa.Text()),
    )
    rows = conn.execute(sa.select(hyp)).mappings().all()
    for r in rows:
        fields = {**r, "class_": r["class"], "scene_id": r["scene_id"]}
        conn.execute(hyp.update().where(hyp.c.id == r["id"]).values(item=hypothesis_item(**fields)))


def downgrade() -> None:
    with op.batch_alter_table("hypotheses") as batch:
        batch.drop_column("item")
