// AnyController<N>: any controller of N joints behind one type (type erasure), so that code
// written once — the bindings' simulate and batch — runs every controller. It is itself a
// controller (control/controller.hpp). The model is shared, not copied; each Data holds the
// wrapped controller's own Data. The price is one virtual call per controller step.
#pragma once

#include <memory>
#include <string>

#include "nlhinf/control/controller.hpp"

namespace nlhinf {

template <int N>
class AnyController {
 public:
  static constexpr int dof = N;
  using JointVec = Vec<N>;

  class Data {
   public:
    struct Base {
      virtual ~Base() = default;
      virtual std::unique_ptr<Base> clone() const = 0;
    };
    explicit Data(std::unique_ptr<Base> p) : p_(std::move(p)) {}
    Data(const Data& o) : p_(o.p_->clone()) {}
    Data& operator=(const Data& o) {
      p_ = o.p_->clone();
      return *this;
    }
    Data(Data&&) noexcept = default;
    Data& operator=(Data&&) noexcept = default;
    Base& get() { return *p_; }
    const Base& get() const { return *p_; }

   private:
    std::unique_ptr<Base> p_;
  };

  template <class C>
  explicit AnyController(std::shared_ptr<const C> model) : impl_(std::make_shared<Impl<C>>(std::move(model))) {}

  Data createData() const { return impl_->createData(); }
  int nv() const { return impl_->nv(); }
  int state_size() const { return impl_->state_size(); }
  std::string state_label(int i) const { return impl_->state_label(i); }
  const JointVec& target() const { return impl_->target(); }
  const JointVec& equilibrium_torque() const { return impl_->equilibrium_torque(); }
  void reset(Data& d, const JointVec& y0) const { impl_->reset(d.get(), y0); }
  const JointVec& step(Data& d, const JointVec& y, double dt) const { return impl_->step(d.get(), y, dt); }
  Eigen::Ref<const Eigen::VectorXd> state(const Data& d) const { return impl_->state(d.get()); }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const { impl_->set_state(d.get(), s); }

 private:
  struct Interface {
    virtual ~Interface() = default;
    virtual Data createData() const = 0;
    virtual int nv() const = 0;
    virtual int state_size() const = 0;
    virtual std::string state_label(int i) const = 0;
    virtual const JointVec& target() const = 0;
    virtual const JointVec& equilibrium_torque() const = 0;
    virtual void reset(typename Data::Base&, const JointVec& y0) const = 0;
    virtual const JointVec& step(typename Data::Base&, const JointVec& y, double dt) const = 0;
    virtual Eigen::Ref<const Eigen::VectorXd> state(const typename Data::Base&) const = 0;
    virtual void set_state(typename Data::Base&, const Eigen::Ref<const Eigen::VectorXd>&) const = 0;
  };

  template <class C>
  struct Impl final : Interface {
    struct Holder final : Data::Base {
      typename C::Data data;
      explicit Holder(typename C::Data d) : data(std::move(d)) {}
      std::unique_ptr<typename Data::Base> clone() const override { return std::make_unique<Holder>(data); }
    };
    static typename C::Data& of(typename Data::Base& b) { return static_cast<Holder&>(b).data; }
    static const typename C::Data& of(const typename Data::Base& b) { return static_cast<const Holder&>(b).data; }

    explicit Impl(std::shared_ptr<const C> m) : model(std::move(m)) {}
    Data createData() const override { return Data(std::make_unique<Holder>(model->createData())); }
    int nv() const override { return model->nv(); }
    int state_size() const override { return model->state_size(); }
    std::string state_label(int i) const override { return model->state_label(i); }
    const JointVec& target() const override { return model->target(); }
    const JointVec& equilibrium_torque() const override { return model->equilibrium_torque(); }
    void reset(typename Data::Base& d, const JointVec& y0) const override { model->reset(of(d), y0); }
    const JointVec& step(typename Data::Base& d, const JointVec& y, double dt) const override {
      return model->step(of(d), y, dt);
    }
    Eigen::Ref<const Eigen::VectorXd> state(const typename Data::Base& d) const override { return model->state(of(d)); }
    void set_state(typename Data::Base& d, const Eigen::Ref<const Eigen::VectorXd>& s) const override {
      model->set_state(of(d), s);
    }
    std::shared_ptr<const C> model;
  };

  std::shared_ptr<const Interface> impl_;
};

}  // namespace nlhinf
