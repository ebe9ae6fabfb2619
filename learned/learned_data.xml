<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="3" decider="fused" rocket="rocket-337bd5b3cf.npz">
  <motion_class name="walk" cyclic="true" loo_right="6" loo_samples="6">
    <motion_object name="walk" length="17" path="walk-7abffc6b74.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true" loo_right="4" loo_samples="6">
    <motion_object name="run" length="12" path="run-e423716b1b.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false" loo_right="5" loo_samples="6">
    <motion_object name="jump" length="22" path="jump-ed69b10d31.motion"/>
  </motion_class>
</learned_data>
