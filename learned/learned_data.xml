<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="2" decider="fused">
  <motion_class name="walk" cyclic="true" loo_right="6" loo_samples="6">
    <motion_object name="walk" length="17" path="walk-baa2f4309d.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true" loo_right="5" loo_samples="6">
    <motion_object name="run" length="12" path="run-63d49c4cbe.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false" loo_right="5" loo_samples="6">
    <motion_object name="jump" length="22" path="jump-71c8d4bde0.motion"/>
  </motion_class>
</learned_data>
