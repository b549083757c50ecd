"""The paper's rule strategies (section V.B): the diesel 744's load following and the hybrid's
diesel-preferred and battery-preferred rules."""
