"""The receding-horizon controller: the preview of the duty (``preview``), its QP (``qp``) and the
closed-loop controller (``controller``)."""
