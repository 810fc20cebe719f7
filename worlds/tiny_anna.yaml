# anna's script in tiny.yaml: a wrong first answer, "yes" when asked if she is sure, then she
# leads across; after that she answers from what she knows (the street graph).
answers:
  - ask: direction
    point_to: W
    route: [left]
  - ask: confirm
    reply: yes
  - ask: cross_street
    reply: yes
